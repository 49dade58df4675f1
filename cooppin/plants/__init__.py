"""Plants: the truth being simulated, behind one interface."""

from cooppin.plants.base import JointSpacePlant, Plant, PlantOutput, Prepared
from cooppin.plants.full_order import BAUMGARTE_KD, BAUMGARTE_KP, FullOrderPlant
from cooppin.plants.pinocchio import PinocchioPlant
from cooppin.plants.reduced import ReducedPlant
from cooppin.signals import Measurement

#: The plant a scenario runs on unless it names another: Pinocchio's constrained dynamics, the fastest
#: (docs/speed.md), held to the numpy full-order plant and the reduced model by ``cooppin check-plants``.
DEFAULT_PLANT = "pinocchio"
#: The plants by the name records, scenarios and the command line use.
PLANTS: dict[str, type[Plant]] = {"pinocchio": PinocchioPlant, "full": FullOrderPlant, "reduced": ReducedPlant}

__all__ = ["BAUMGARTE_KD", "BAUMGARTE_KP", "DEFAULT_PLANT", "FullOrderPlant", "JointSpacePlant", "Measurement",
           "PLANTS", "PinocchioPlant", "Plant", "PlantOutput", "Prepared", "ReducedPlant"]
