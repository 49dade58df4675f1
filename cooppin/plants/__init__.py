"""Plants: the truth being simulated, behind one interface."""

from cooppin.plants.base import Measurement, Plant, PlantOutput, Prepared
from cooppin.plants.full_order import BAUMGARTE_KD, BAUMGARTE_KP, FullOrderPlant
from cooppin.plants.reduced import ReducedPlant

__all__ = ["BAUMGARTE_KD", "BAUMGARTE_KP", "FullOrderPlant", "Measurement", "Plant", "PlantOutput", "Prepared",
           "ReducedPlant"]
