"""nnfb: real-time, actionable feedback for simulation-based training (Ma et al., IJCAI 2017).

Typical use::

    from nnfb import load_strokes, train_bundle, generate_feedback, FeedbackSettings
    train = load_strokes("sample_data/mastoidectomy.csv", require_labels=True)
    bundle = train_bundle(train, kinds=("nn",), random_state=0)
    session = load_strokes("sample_data/sessions/N07-S1.csv", features=bundle.feature_names)
    run = generate_feedback(bundle, session, methods="nnfb", settings=FeedbackSettings(max_changes=1))
    print(run.results[0].message)   # "Increase drill force from 0.22 N to 0.48 N."
"""

from nnfb.bundle import ModelBundle, train_bundle
from nnfb.constraints import FeedbackProblem, FeedbackSettings, check_targets
from nnfb.data import StrokeTable, load_strokes, validate_frame
from nnfb.errors import BundleError, ConstraintViolation, InputError, NNFBError, NotFittedError, SolverError
from nnfb.feedback import generate_feedback
from nnfb.methods import METHODS, PAPER_METHODS, get_method
from nnfb.results import Change, FeedbackResult, FeedbackRun
from nnfb.schema import FeatureSpec, Schema
from nnfb.version import __version__

__all__ = [
    "METHODS",
    "PAPER_METHODS",
    "BundleError",
    "Change",
    "ConstraintViolation",
    "FeatureSpec",
    "FeedbackProblem",
    "FeedbackResult",
    "FeedbackRun",
    "FeedbackSettings",
    "InputError",
    "ModelBundle",
    "NNFBError",
    "NotFittedError",
    "Schema",
    "SolverError",
    "StrokeTable",
    "__version__",
    "check_targets",
    "generate_feedback",
    "get_method",
    "load_strokes",
    "train_bundle",
    "validate_frame",
]
