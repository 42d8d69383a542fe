"""holocrack: crack detection by holomorphic neural networks and genetic optimization.

The open companion of Hund, Cuenca, Andriollo, Eng. Fract. Mech. 2026.
"""

from .detection import detect
from .experiments import Experiment, experiment
from .objective import add_noise, detection_error, fitness
from .problem import Crack, Plate, Problem, SearchSpace, Sensors, strain_from_stress
from .responses import Model, Responses
from .run import Run
from .version import __version__

__all__ = [
    "Crack",
    "Experiment",
    "Model",
    "Plate",
    "Problem",
    "Responses",
    "Run",
    "SearchSpace",
    "__version__",
    "Sensors",
    "add_noise",
    "detect",
    "detection_error",
    "experiment",
    "fitness",
    "strain_from_stress",
]
