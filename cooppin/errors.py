"""One exception family for cooppin.

Every error cooppin raises on purpose derives from :class:`CoopPinError`, so a
user catches one thing. Messages are one line and name the cause: the file,
the frame, the time or the value that was wrong. The command-line entry points
print ``cooppin: error: <message>`` and exit with :attr:`CoopPinError.exit_code`.
"""

from __future__ import annotations

from collections.abc import Iterable

#: How many names a message shows before it gives only their count.
SHOWN_NAMES = 8
#: The longest a name is shown in a message [characters].
SHOWN_NAME_LENGTH = 60


def name_list(names: Iterable[object], shown: int = SHOWN_NAMES) -> str:
    """Names for a one-line message: every one when they are few, else the first few and the count.

    ``["a", "b"]`` gives ``"a, b"``; 140,000 tips give ``"tip0, ..., tip7, ... (140000 in all)"``.
    A name longer than :data:`SHOWN_NAME_LENGTH` characters is cut, so a message stays bounded
    whatever the input held.

    Args:
        names: The names (anything with a ``str``).
        shown: How many are shown before only their count.
    """
    items = list(names)
    cut = [s if len(s) <= SHOWN_NAME_LENGTH else s[: SHOWN_NAME_LENGTH - 3] + "..."
           for s in map(str, items[:shown])]
    more = "" if len(items) <= shown else f", ... ({len(items)} in all)"
    return ", ".join(cut) + more


class CoopPinError(Exception):
    """Base class of every cooppin error.

    Attributes:
        sample_time: When a run found this error at one of its logged samples, that sample's
            time [s] (the run stops there); None otherwise.
    """

    #: Process exit code used by the command-line entry points.
    exit_code = 1
    sample_time: float | None = None


class InputError(CoopPinError):
    """Something the user gave (a file, an option, a value) is not usable."""

    exit_code = 2


class URDFError(InputError):
    """A URDF file is missing, malformed, unsafe or does not describe a usable arm.

    Args:
        path: The URDF file.
        cause: What is wrong with it.
    """

    def __init__(self, path: object, cause: str):
        self.path = str(path)
        self.cause = cause
        super().__init__(f"{self.path}: {cause}")


class FrameNotFound(URDFError):
    """The requested end-effector frame is not reachable from the root link.

    Args:
        path: The URDF file.
        frame: The frame asked for.
        available: The frames that exist.
    """

    def __init__(self, path: object, frame: str, available: list[str]):
        self.frame = frame
        self.available = list(available)
        super().__init__(path, f"no frame named {frame!r}; frames that exist: {name_list(self.available)}")


class DOFMismatch(URDFError):
    """The arm's DOF differs from the task dimension (the paper's Assumption 1)."""


class RobotNotFound(InputError):
    """A robot name that neither is a file nor names an example-robot-data robot."""


class ScenarioError(InputError):
    """A scenario file or value is invalid (unknown key, wrong shape, bad unit...)."""


class OptionError(InputError):
    """A command-line option or a parameter value is out of its domain."""


class KinematicsError(CoopPinError):
    """Inverse kinematics failed: the pose is out of reach or did not converge."""

    exit_code = 3


class SingularityError(KinematicsError):
    """A Jacobian (J_e or J_o^T J_o) is singular or too ill-conditioned to invert."""


class SimulationError(CoopPinError):
    """A run had to stop (non-finite state, singular configuration, IK failure).

    Its :attr:`~CoopPinError.sample_time` says at which logged sample, when a sample's check found it.
    """

    exit_code = 3


class UserCodeError(CoopPinError):
    """Code of the user's (a controller's ``__init__`` or ``law``, a plug-in file) failed or returned a bad value.

    Args:
        message: The one-line message.
        user_traceback: See the attribute.

    Attributes:
        user_traceback: The traceback of a real exception, cut to the user's own frames
            (formatted lines, "" when the user's code returned a bad value rather than raising).
    """

    def __init__(self, message: str, user_traceback: str = ""):
        super().__init__(message)
        self.user_traceback = user_traceback


class ControllerError(UserCodeError, SimulationError):
    """A controller's ``law`` or ``state_derivative`` raised, or returned a wrong shape, type or value.

    The run stops there (exit code 3), every sample before it kept.
    """

    exit_code = 3


class PluginError(UserCodeError, OptionError):
    """A controller's file failed to import, or its ``__init__`` raised (exit code 2)."""

    exit_code = 2


class MissingOptionalDependency(CoopPinError):
    """An optional package (meshcat, matplotlib) is needed but not installed."""

    exit_code = 2


class Terminated(KeyboardInterrupt):
    """SIGTERM, turned into an interrupt by the command-line entry points (:func:`cooppin.cli.run`).

    A run that receives it stops like one interrupted by Ctrl-C: every sample logged
    before it is kept, the record says ``interrupted``, and the process exits 143
    (128 + SIGTERM), the code a shell reports for a terminated process.

    Args:
        message: The message.
    """

    exit_code = 143

    def __init__(self, message: str = "terminated (SIGTERM)"):
        super().__init__(message)
