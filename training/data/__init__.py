"""Flight data: µSD logs (``usdlog``), the dataset format (``dataset``, ``chunks``), µSD import
(``importer``), ``Flight`` and the training-grade check (``flight``), lift-off, gaps and the scoring window
(``segments``), the reference-PID agreement (``agreement``) and synthetic flights (``synthetic``).

The names training and evaluation use are re-exported here.
"""

from training.data.dataset import Dataset, DatasetWriter, RepairReport, open_dataset, repair_dataset
from training.data.flight import Flight, load_flight, require_training_grade
from training.data.importer import import_usdlog
from training.data.segments import FlightWindow, flight_window, lift_off_index, segments
from training.data.synthetic import synthetic_flight, write_synthetic_dataset
from training.data.usdlog import UsdLog, read_usdlog, write_usdlog

__all__ = [
    "Dataset",
    "DatasetWriter",
    "Flight",
    "FlightWindow",
    "RepairReport",
    "UsdLog",
    "flight_window",
    "import_usdlog",
    "lift_off_index",
    "load_flight",
    "open_dataset",
    "read_usdlog",
    "repair_dataset",
    "require_training_grade",
    "segments",
    "synthetic_flight",
    "write_synthetic_dataset",
    "write_usdlog",
]
