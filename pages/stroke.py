"""Stroke: NNFB's suggestion for one stroke and whether it is enough, why the stroke is novice-like, other changes
to coach, the other methods side by side, the educator's decision (accept, reject or edit, with a note), the
stroke against experts and novices, and a what-if editor (the parts: :mod:`ui.stroke`)."""

from __future__ import annotations

from ui.frame import review_context
from ui.state import selected_stroke
from ui.stroke import stroke_header, stroke_review

ctx = review_context()
row = selected_stroke(ctx)
stroke_header(ctx, row)
stroke_review(ctx, row)
