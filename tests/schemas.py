"""Schemas the tests share."""

from __future__ import annotations

from nnfb.schema import Schema


def speed_relation_schema(force: str = "force") -> Schema:
    """The smallest schema with a relation: stroke length, drill speed (= stroke length / duration), duration and a
    force column named ``force``; no ranges, everything else the defaults."""
    return Schema.from_dict(
        {
            "version": 2,
            "features": {
                "stroke_length": {},
                "drill_speed": {"derived": "stroke_length / duration"},
                "duration": {},
                force: {},
            },
        }
    )
