"""A trained model bundle: schema, scaling, the network (and the forest), saved as plain data and signed.

Layout of a bundle directory (bundle format 2, as agreed for issues 13–16)::

    manifest.json   sha256 of every other file, signed (HMAC-SHA256) with this installation's key (nnfb.integrity)
    metadata.json   format, nnfb version, schema, scaler, per-kind records, training summary, expert quantiles, advice
    nn.npz          the network: float64 arrays W1 (H, m), b1 (H,), W2 (2, H), b2 (2,)
    forest.npz      the random forest's node arrays, if trained

Loading (:meth:`ModelBundle.load`) refuses symbolic links and anything but plain files, then checks the manifest's
signature, refuses missing or extra files, checks every file's hash, and then every metadata value for consistency
(:mod:`nnfb.bundle.checks`). Nothing is unpickled and torch is never imported: the network is numpy
(:class:`~nnfb.models.network.TrainedNetwork`). A bundle signed by another installation is refused until the user
vouches for it (``python -m nnfb trust-model DIR``); one of format 1 names ``python -m nnfb convert-model``.
:meth:`ModelBundle.files` and :meth:`ModelBundle.from_files` carry a bundle as ``{name: bytes}`` for the session
library, which keeps the hashes itself and so is the trust root for bundles it stores.

Modules: ``strict`` (file names, strict JSON, the value :class:`~nnfb.bundle.strict.Checker`), ``checks`` (the
manifest's shape and every metadata value), ``kinds`` (each model kind's training, file and checked reading),
``storage`` (the folder on disk, the files its manifest lists, atomic writing), ``core`` (:class:`ModelBundle`),
``training`` (:func:`train_bundle`), ``trust`` (:func:`trust_bundle`) and ``format1`` (reading and converting the
old format).
"""

# The ``X as X`` names are the package's helpers from before it was split into modules: importable from here as
# they were, but not part of ``__all__``.
from nnfb.bundle.core import TRUST_COMMAND as TRUST_COMMAND
from nnfb.bundle.core import ExpertModel, ModelBundle, check_bundle_destination
from nnfb.bundle.core import ModelSet as ModelSet
from nnfb.bundle.kinds import MODEL_KINDS, NN_FILE, ModelKind
from nnfb.bundle.storage import check_listed_files as check_listed_files
from nnfb.bundle.storage import read_listed_files as read_listed_files
from nnfb.bundle.storage import read_manifest as read_manifest
from nnfb.bundle.strict import FORMAT_TAG, MANIFEST_FILE, METADATA_FILE
from nnfb.bundle.training import check_seed, train_bundle
from nnfb.bundle.training import majority_words as majority_words
from nnfb.bundle.training import network_records as network_records
from nnfb.bundle.training import participant_groups as participant_groups
from nnfb.bundle.training import valid_bounds_from_data as valid_bounds_from_data
from nnfb.bundle.trust import TrustResult, trust_bundle

__all__ = [
    "FORMAT_TAG",
    "MANIFEST_FILE",
    "METADATA_FILE",
    "MODEL_KINDS",
    "NN_FILE",
    "ExpertModel",
    "ModelBundle",
    "ModelKind",
    "TrustResult",
    "check_bundle_destination",
    "check_seed",
    "train_bundle",
    "trust_bundle",
]
