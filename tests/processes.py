"""Python in a fresh process: for what only a new interpreter shows, such as which modules an import pulls in."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def fresh_python(code: str) -> str:
    """What ``python -c CODE`` prints (stripped), run in a new interpreter; ``CODE`` may be indented as a whole."""
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, check=True)
    return done.stdout.strip()
