"""Learning from demonstration: demo files, time alignment, GMM fit (K by BIC), GMR reference.

Typical use::

    from vicbench.learning import GMMFitConfig, ReferenceTrajectory, learn_from_directory

    result = learn_from_directory("demos/", "model.npz", GMMFitConfig(k_min=4, k_max=20))
    reference = ReferenceTrajectory.from_model(result.model)  # 1 kHz grid
    sample = reference.at(3.217)  # x_d, xd_d, f_d, covariance
"""

from __future__ import annotations

from vicbench.learning.alignment import ALIGNMENT_METHODS, AlignedDemos, AlignmentMethod, align_demos, dtw_path
from vicbench.learning.columns import COLUMN_UNITS, COLUMNS, OUTPUT_COLUMNS
from vicbench.learning.demo_set import DEMO_FILE_PATTERN, demo_paths, load_demo_set, save_demo_set
from vicbench.learning.demonstration import (
    DEMO_FIELDS,
    DEMO_FORMAT_NAME,
    DEMO_FORMAT_VERSION,
    SAMPLE_RATE_HZ,
    AdmittanceLevel,
    Demonstration,
    FieldSpec,
    Mode,
    load_demo,
    save_demo,
    sidecar_path,
)
from vicbench.learning.fit_config import INIT_METHODS, GMMFitConfig
from vicbench.learning.gmm import FitReport, ProgressCallback, fit_gmm
from vicbench.learning.gmm_model import GMMModel, validate_gmm_arrays
from vicbench.learning.gmr import GMR, GMRResult, gmr
from vicbench.learning.learn import LearnResult, fit_reference, learn_from_directory, learn_reference
from vicbench.learning.model_io import MODEL_FORMAT_NAME, MODEL_FORMAT_VERSION, load_model, save_model
from vicbench.learning.reference import ReferenceSample, ReferenceTrajectory
from vicbench.learning.synthetic import SyntheticCleaningTask, synthetic_cleaning_demos

__all__ = [
    "ALIGNMENT_METHODS",
    "COLUMNS",
    "COLUMN_UNITS",
    "DEMO_FIELDS",
    "DEMO_FILE_PATTERN",
    "DEMO_FORMAT_NAME",
    "DEMO_FORMAT_VERSION",
    "GMR",
    "INIT_METHODS",
    "MODEL_FORMAT_NAME",
    "MODEL_FORMAT_VERSION",
    "OUTPUT_COLUMNS",
    "SAMPLE_RATE_HZ",
    "AdmittanceLevel",
    "AlignedDemos",
    "AlignmentMethod",
    "Demonstration",
    "FieldSpec",
    "FitReport",
    "GMMFitConfig",
    "GMMModel",
    "GMRResult",
    "LearnResult",
    "Mode",
    "ProgressCallback",
    "ReferenceSample",
    "ReferenceTrajectory",
    "SyntheticCleaningTask",
    "align_demos",
    "demo_paths",
    "dtw_path",
    "fit_gmm",
    "fit_reference",
    "gmr",
    "learn_from_directory",
    "learn_reference",
    "load_demo",
    "load_demo_set",
    "load_model",
    "save_demo",
    "save_demo_set",
    "save_model",
    "sidecar_path",
    "synthetic_cleaning_demos",
    "validate_gmm_arrays",
]
