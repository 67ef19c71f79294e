"""The raw log boundary: what loads, what is refused with one clear line, what only warns."""

from __future__ import annotations

import numpy as np
import pytest

from nnfb.errors import InputError
from nnfb.trajectory import load_raw_log

GOOD = b"time,x,y,z,force,drill\n0.00,1,2,3,0.5,1\n0.01,1.1,2,3,0.5,1\n0.02,1.2,2,3,0.6,0\n"


def load(text: str | bytes, name: str = "log.csv"):
    return load_raw_log(text.encode() if isinstance(text, str) else text, name=name)


def test_a_plain_log_loads_with_its_columns():
    log = load(GOOD)
    assert len(log) == 3
    assert log.time.tolist() == [0.0, 0.01, 0.02]
    assert log.position[1].tolist() == [1.1, 2.0, 3.0]
    assert log.force.tolist() == [0.5, 0.5, 0.6]
    assert log.drill.tolist() == [True, True, False]
    assert log.sample_rate == pytest.approx(100.0)
    assert log.sessions[0].participant is None and log.context_columns == ()
    assert not log.position.flags.writeable


def test_names_in_any_case_semicolons_decimal_commas_and_force_components():
    text = "Time;X;Y;Z;Force_X;force_y;FORCE_Z;Drill\n0;1,5;0;0;0,3;0,4;0;on\n0,02;1,6;0;0;0;0;0,5;OFF\n"
    log = load(text)
    assert log.position[:, 0].tolist() == [1.5, 1.6]
    assert log.force.tolist() == pytest.approx([0.5, 0.5])  # the magnitude of the components
    assert log.drill.tolist() == [True, False]


def test_sessions_and_context_columns():
    text = (
        "participant,session,time,x,y,z,magnification,procedure\n"
        "E1,S1,0,0,0,0,10,mastoid\nE1,S1,0.1,1,0,0,10,mastoid\nE1,S2,0,0,0,0,16,mastoid\n"
    )
    log = load(text)
    assert [(s.participant, s.session, s.start, s.stop) for s in log.sessions] == [
        ("E1", "S1", 0, 2),
        ("E1", "S2", 2, 3),
    ]
    assert log.context_columns == ("magnification", "procedure")
    assert log.context["magnification"].tolist() == [10, 10, 16]
    assert log.context["procedure"].tolist() == ["mastoid"] * 3


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("time,x,y\n0,1,2\n", r"column 'z' is missing; a raw log needs time \(s\) and x, y, z \(mm\)"),
        ("time,x,y,z\n", r"has a header but no samples"),
        ("time,x,y,z\n0,1,2,3\n0.1,a,2,3\n", r"column 'x' has text 'a' on line 3 where a number is expected"),
        ("time,x,y,z\n0,1,2,3\n0.1,,2,3\n", r"column 'x' has 1 empty or NaN value, first on line 3"),
        ("time,x,y,z\n0,1,2,3\n0.1,NaN,2,3\n", r"column 'x' has 1 empty or NaN value, first on line 3"),
        ("time,x,y,z\n0,1,2,3\n0,1,2,3\n", r"time 0 on line 3 repeats line 2.*remove the duplicate sample"),
        ("time,x,y,z\n0.2,1,2,3\n0.1,1,2,3\n", r"time goes back from 0.2 to 0.1 on line 3; sort the samples"),
        (
            "session,time,x,y,z\nA,0,1,2,3\nB,0,1,2,3\nA,1,1,2,3\n",
            r"session 'A' appears again on line 4 after other sessions",
        ),
        ("time,x,y,z,force\n0,1,2,3,-0.2\n", r"column 'force' has 1 negative value, first -0.2 on line 2"),
        ("time,x,y,z,drill\n0,1,2,3,maybe\n", r"column 'drill' has 'maybe' on line 2 .*1/0, on/off"),
        ("time,x,y,z,force,force_x\n0,1,2,3,1,1\n", r"both 'force' and 'force_x'"),
        ("time,x,y,z,force_x,force_y\n0,1,2,3,1,1\n", r"'force_z' is missing"),
        ("time,x,y,z,stroke\n0,1,2,3,1\n", r"column 'stroke' is reserved in a raw log"),
        ("time,x,X,y,z\n0,1,1,2,3\n", r"column name 'X' appears twice"),
        ("participant,time,x,y,z\n,0,1,2,3\n", r"column 'participant' is empty on line 2"),
    ],
)
def test_bad_logs_give_one_clear_line(text, match):
    with pytest.raises(InputError, match=match) as info:
        load(text)
    message = str(info.value)
    assert "\n" not in message and message.startswith("'log.csv'")


def test_not_a_csv_and_missing_file_use_the_loader_wording(tmp_path):
    with pytest.raises(InputError, match="is a PNG image, not CSV text"):
        load(b"\x89PNG\r\n\x1a\n....")
    with pytest.raises(InputError, match="does not exist"):
        load_raw_log(tmp_path / "missing.csv")


def _log(times, scale=1.0, force=0.5):
    rows = [f"{t:.6f},{scale * 3 * np.sin(t):.6f},{scale * 2 * np.cos(t):.6f},0,{force}" for t in times]
    return "time,x,y,z,force\n" + "\n".join(rows) + "\n"


def test_a_clean_log_has_no_warnings():
    assert load(_log(np.arange(300) / 30.0)).warnings == ()


@pytest.mark.parametrize(
    ("times", "scale", "force", "match"),
    [
        (np.arange(300) * 33.0, 1.0, 0.5, r"if time is in milliseconds, divide it by 1000"),
        (np.arange(300) / 30.0, 0.001, 0.5, r"if x, y, z are in metres, multiply them by 1000"),
        (np.arange(300) / 30.0, 1e4, 0.5, r"if x, y, z are in micrometres, divide them by 1000"),
        (np.arange(300) / 30.0, 1.0, 400.0, r"if force is in mN or grams-force, convert it to N"),
        (np.arange(300) / 4.0, 1.0, 0.5, r"sampled at about 4 Hz; segmentation is designed and measured for 15-100"),
        (
            np.concatenate([np.arange(100), np.arange(200, 400)]) / 30.0,
            1.0,
            0.5,
            r"1 gap in the sampling longer than 3 x the median interval .* first after line 101",
        ),
    ],
)
def test_suspicious_units_and_gaps_warn(times, scale, force, match):
    log = load(_log(times, scale, force))
    assert any(__import__("re").search(match, w) for w in log.warnings), log.warnings
