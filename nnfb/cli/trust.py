"""``python -m nnfb trust-model DIR``: vouch for a bundle saved by another installation (sign it with this key).

Check every file of the bundle against its manifest and every recorded value for consistency, then sign the
manifest with this installation's key, so the bundle loads here. Only do this for a bundle whose origin you trust:
signing says that you vouch for it.
"""

from __future__ import annotations

import argparse

from nnfb.cli.options import MODEL_DIR
from nnfb.text import quote

DESCRIPTION = __doc__.split("\n\n")[1]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("directory", type=MODEL_DIR, metavar="DIR", help="the model bundle folder")


def run(args: argparse.Namespace) -> int:
    from nnfb.bundle import trust_bundle

    result = trust_bundle(args.directory)
    t = result.bundle.training
    what = (
        f"model {result.bundle.model_id} ({', '.join(result.bundle.models)}), trained on {t['n_strokes']} "
        f"strokes of {quote(t['source'])} by nnfb {result.bundle.version}"
    )
    if result.signed:
        print(
            f"Trusted {what}: signed with this installation's key {result.key_id} (it was signed with "
            f"{result.previous_key_id})."
        )
    else:
        print(f"Already trusted: {what} is signed with this installation's key {result.key_id}; nothing changed.")
    return 0
