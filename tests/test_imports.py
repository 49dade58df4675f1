"""What ``import cooppin`` costs: the public names load on first use (PEP 562), heavy packages not at all.

Each check runs in a fresh interpreter (``sys.modules`` of the test process holds everything the
other tests imported). A test here fails when someone re-adds an eager import of a heavy package.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from tests.conftest import REPO

#: Packages a plain ``import cooppin`` must not import (each takes a tenth of a second or more).
HEAVY = ("scipy.integrate", "scipy.optimize", "matplotlib", "pyarrow", "meshcat", "yourdfpy", "trimesh", "tqdm",
         "pandas", "cooppin.study", "cooppin.theory", "cooppin.viz")


def _python(code: str) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter that imports this checkout's cooppin."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=120,
                          cwd=REPO, env=env)
    assert proc.returncode == 0, proc.stderr
    return proc


def _loaded_after(statements: str) -> list[str]:
    """Which of :data:`HEAVY` are in ``sys.modules`` after ``statements``."""
    proc = _python(f"""
        import json, sys
        {statements}
        print(json.dumps([m for m in {list(HEAVY)!r} if m in sys.modules]))
    """)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_import_cooppin_imports_no_heavy_package():
    assert _loaded_after("import cooppin") == []


def test_the_default_runs_modules_defer_scipy_integrate_and_the_viewers():
    """The run's own modules (and ``--help``) load without scipy.integrate; the integrator names are there."""
    loaded = _loaded_after("import cooppin.runner, cooppin.cli.simulate, cooppin.__main__; "
                           "from cooppin.sim.integrators import METHODS, IMPLICIT; assert 'lsoda' in METHODS")
    assert not {"scipy.integrate", "sksundae", "matplotlib", "pyarrow", "meshcat", "cooppin.study",
                "cooppin.viz"} & set(loaded)


def test_every_public_name_resolves_in_a_fresh_interpreter():
    proc = _python("""
        import importlib, json
        import cooppin

        missing = [n for n in cooppin.__all__ if n not in dir(cooppin)]
        bad = []
        for name in cooppin.__all__:
            value = getattr(cooppin, name)
            where = cooppin._LAZY.get(name)
            if where is not None and getattr(importlib.import_module(where), name) is not value:
                bad.append(name)
        namespace = {}
        exec("from cooppin import *", namespace)
        print(json.dumps({"missing": missing, "bad": bad, "star": sorted(set(cooppin.__all__) - set(namespace))}))
    """)
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == {"missing": [], "bad": [], "star": []}


def test_the_lazy_table_and_all_agree():
    import cooppin

    eager = {name for name in cooppin.__all__ if name in vars(cooppin) and name not in cooppin._LAZY}
    assert set(cooppin._LAZY) <= set(cooppin.__all__)
    assert set(cooppin.__all__) == set(cooppin._LAZY) | eager
    with pytest.raises(AttributeError, match="no attribute 'not_a_name'"):
        cooppin.not_a_name  # noqa: B018 - the lookup is the test


def test_solver_class_is_the_librarys():
    """Each adaptive method is the library's own solver class: SUNDIALS' CVODE, or scipy's."""
    from scipy import integrate
    from sksundae.cvode import CVODE

    from cooppin.sim.integrators import ADAPTIVE, solver_class

    assert solver_class("cvode") is CVODE
    for method, (module, name) in ADAPTIVE.items():
        if method != "cvode":
            assert module == "scipy.integrate" and solver_class(method) is getattr(integrate, name)
