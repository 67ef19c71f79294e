"""Opening the dashboard in AppTest: ``app.py`` itself, started on the page under test.

``AppTest.from_file("app.py")`` and ``switch_page`` before the first run, as a browser opening ``/stroke`` directly
would; the sidebar and the page are both in the result (``at.sidebar``, ``at.title``...).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from streamlit.testing.v1 import AppTest

ROOT = Path(__file__).resolve().parents[2]
APP = str(ROOT / "app.py")
TIMEOUT = 240  # the first run trains the models
SESSIONS = ROOT / "sample_data" / "sessions"


BOXES = ("Success", "Warning", "Info", "Error")


def suggestion(at: AppTest) -> tuple[str, str, str]:
    """NNFB's suggestion on the Stroke page: (box kind — ``success``, ``warning``, ``info`` —, the box's words, the
    sentence shown as plain text right after it)."""
    nodes = list(at.main)
    start = next(i for i, n in enumerate(nodes) if type(n).__name__ == "Subheader" and n.value == "NNFB's suggestion")
    box = next(i for i in range(start, len(nodes)) if type(nodes[i]).__name__ in BOXES)
    text = next(i for i in range(box, len(nodes)) if type(nodes[i]).__name__ == "Text")
    return type(nodes[box]).__name__.lower(), nodes[box].value, nodes[text].value


def unescaped(markdown: str) -> str:
    """What a Markdown string escaped by ``ui.widgets.literal`` shows."""
    return re.sub(r"\\(.)", r"\1", markdown).replace("\u2060", "")  # ui.widgets.inline_text's joiner is invisible


@dataclass(frozen=True)
class ShownTable:
    """A table as the reader sees it: ``value`` with st.table's Markdown escapes removed; ``key`` the element's."""

    key: str | None
    value: pd.DataFrame


def shown_tables(at: AppTest) -> list[ShownTable]:
    """Every ``st.dataframe`` and ``st.table`` on the page; the tables' text cells and headers unescaped
    (``ui.widgets.wrapped_table`` escapes them, since st.table renders Markdown)."""
    out = [ShownTable(df.key, df.value) for df in at.dataframe]
    for table in at.table:
        value = table.value.rename(columns=lambda c: unescaped(str(c)))
        for column in value.columns:
            if value[column].dtype == object or pd.api.types.is_string_dtype(value[column]):
                value[column] = [unescaped(v) if isinstance(v, str) else v for v in value[column]]
        out.append(ShownTable(getattr(table, "key", None), value))
    return out


def open_app(
    page: str = "pages/overview.py", timeout: float = TIMEOUT, secrets: Mapping[str, Any] | None = None, **state
) -> AppTest:
    """``app.py`` opened on ``page`` (a file under ``pages/``) with ``secrets`` (``st.secrets``) and ``state`` put
    into the session state first."""
    at = AppTest.from_file(APP, default_timeout=timeout)
    for key, value in (secrets or {}).items():
        at.secrets[key] = value
    for key, value in state.items():
        at.session_state[key] = value
    at.switch_page(page)
    at.run()
    assert not at.exception, at.exception
    return at


# -- the "held-out" data of the walk (issue 14): other metrics than the sample model's -----------------------------


def heldout_training() -> bytes:
    """A training table of 3,000 strokes with ``tip_force`` instead of ``drill_force`` and a ``magnification``."""
    frame = pd.read_csv(ROOT / "sample_data" / "mastoidectomy.csv").sample(3000, random_state=0).sort_index()
    frame["magnification"] = np.random.default_rng(0).choice([6.0, 8.0, 10.0], len(frame))
    return frame.rename(columns={"drill_force": "tip_force"}).to_csv(index=False).encode()


def three_sessions(with_magnification: bool = True) -> bytes:
    """Three sessions of one trainee (P11-S1, S2, S3: 320, 300 and 280 strokes) in one file."""
    parts = []
    for i in (1, 2, 3):
        part = pd.read_csv(SESSIONS / f"novice13_session{i}.csv")
        part["participant"], part["session"] = "P11", f"P11-S{i}"
        parts.append(part)
    frame = pd.concat(parts, ignore_index=True)
    if with_magnification:
        frame["magnification"] = 8.0
        frame = frame.rename(columns={"drill_force": "tip_force"})
    return frame.to_csv(index=False).encode()
