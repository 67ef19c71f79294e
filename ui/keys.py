"""Every ``st.session_state`` key the shared state uses, in one place (widgets use them as ``key=``).

Pages keep their own widget keys (``"stroke.pick"``, ``"live.speed"``...) next to the widgets; a key that more than
one module reads lives here.
"""

from __future__ import annotations


class Keys:
    """Stable ``st.session_state`` keys. Names starting with ``_nnfb.`` are internal (no widget shows them)."""

    # sidebar widgets
    TRAINING = "nnfb.training_choice"
    TRAINING_UPLOAD = "nnfb.training_upload"
    SCHEMA_UPLOAD = "nnfb.schema_upload"
    TRAIN_SIZE = "nnfb.train_size"
    SESSION = "nnfb.session_choice"
    SESSION_UPLOAD = "nnfb.session_upload"
    MAX_CHANGES = "nnfb.max_changes"
    MAX_CHANGES_NOTE = "_nnfb.max_changes_note"  # (model key, C, words) said under C after it was lowered to C
    LAM = "nnfb.lam"
    EXPERT_RANGE = "nnfb.expert_range"
    EPS = "nnfb.eps"
    TYPICALITY = "nnfb.typicality"  # NNFB's β set on the Tuning page: a number, "model" (the model's own) or "other"
    TYPICALITY_TYPED = "nnfb.typicality_typed"  # the β typed on the Tuning page, applied while TYPICALITY is "other"
    METHODS = "nnfb.methods"
    SEED = "nnfb.seed"
    RETRAIN = "nnfb.retrain"
    STORE_UPLOADS = "nnfb.store_uploads"  # keep uploaded training tables and sessions in the session library
    RESEARCH = "nnfb.research"  # the research view: Benchmark page, ε, seed, method-internal columns, Figure 3
    PICK = "nnfb.pick"  # the session picker's widget (pages draw it); its value is kept in PICKED
    # settings made on pages
    BOUNDS = "nnfb.bounds"  # {feature: (lower, upper)} in original units; None keeps the schema's bound
    FROZEN = "nnfb.frozen"  # sorted list of frozen feature names
    STROKE = "nnfb.stroke"  # (session key, row) of the stroke opened on the Stroke page
    PROGRESS_TRAINEE = "progress.trainee"  # the trainee the Progress page shows (the Sessions page sets it)
    PICKED = "_nnfb.picked"  # {fingerprint of a file: (participant, session) picked out of it}
    PINNED_MODEL = "_nnfb.pinned_model"  # (hash, label) of a stored model chosen by opening a session with it
    PENDING_TRAINING = "_nnfb.pending_training_choice"
    WHATIF = "_nnfb.whatif"  # (session key, row, values) the what-if editor shows, kept across page switches
    # What was accepted last, so a bad upload never replaces good data.
    UPLOADED_TRAINING = "_nnfb.uploaded_training"  # the StrokeTable of the accepted training upload
    UPLOADED_SCHEMA = "_nnfb.uploaded_schema"  # the file name of the schema uploaded with it (None: none)
    TRAINING_STATUS = "_nnfb.training_status"  # (kind, message, warnings) of the last training upload
    TRAINING_SEEN = "_nnfb.training_seen"
    UPLOADED_SESSION = "_nnfb.uploaded_session"  # (StrokeTable, file name) of the accepted session upload
    UPLOADED_IDS = "_nnfb.uploaded_ids"  # {fingerprint of a session: stored id} of uploads kept in the library
    SESSION_STATUS = "_nnfb.session_status"  # (kind, message, warnings) of the last session upload
    SESSION_SEEN = "_nnfb.session_seen"
    OPENED_SESSION = "_nnfb.opened_session"  # (StrokeTable, label, stored id) of a library session opened for review
    PENDING_SESSION = "_nnfb.pending_session_choice"
    MODEL_OPTIONS = "_nnfb.model_options"  # (train size, seed) the current model was trained with
    LAST_TRAINING = "_nnfb.last_training"
    LAST_SESSION = "_nnfb.last_session"
    PAGE = "_nnfb.page"  # the url path of the page of the latest whole run (fragment reruns do not count)
    ARRIVED = "_nnfb.arrived"  # whether this run's page is another than the previous run's (the user came to it)
    SESSION_KEY = "_nnfb.session_key"  # key of the session reviewed in the latest run
