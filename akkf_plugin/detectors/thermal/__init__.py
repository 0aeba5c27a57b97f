"""The thermal drone detector and its parts: frame normalisation, camera motion, registered background, box calibration.

:class:`ThermalDetector` is what ``akkf track`` and ``akkf eval --detector hotspot`` use by default.
"""

from .background import DwellMap, RegisteredBackground
from .calibration import BoxCalibration, fit_box_calibration
from .detector import ThermalDetector, ThermalParams
from .motion import PhaseCorrelationMotion
from .normalize import FrameNormalizer, to_gray

__all__ = ("BoxCalibration", "DwellMap", "FrameNormalizer", "PhaseCorrelationMotion", "RegisteredBackground",
           "ThermalDetector", "ThermalParams", "fit_box_calibration", "to_gray")
