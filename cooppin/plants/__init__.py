"""Plants: the truth being simulated, behind one interface."""

from cooppin.plants.base import Plant, PlantOutput, Prepared
from cooppin.plants.full_order import BAUMGARTE_KD, BAUMGARTE_KP, FullOrderPlant
from cooppin.plants.reduced import ReducedPlant
from cooppin.signals import Measurement

#: The plants by the name records, scenarios and the command line use.
PLANTS: dict[str, type[Plant]] = {"full": FullOrderPlant, "reduced": ReducedPlant}

__all__ = ["BAUMGARTE_KD", "BAUMGARTE_KP", "FullOrderPlant", "Measurement", "PLANTS", "Plant", "PlantOutput",
           "Prepared", "ReducedPlant"]
