"""Dashboard latency: cold start in a real browser, and the server time of a λ / C / bound change.

Usage (from the repository root)::

    .venv/bin/python benchmarks/bench_app.py            # both measurements
    .venv/bin/python benchmarks/bench_app.py --skip-browser

1. Cold start: ``streamlit run app.py`` on a free port with the default settings (sample data, default training
   subset), Chromium opens the Stroke page, and the clock stops when NNFB's suggestion is on screen. Twice: the
   very first start (empty model cache: the models train; the training time is read from the sidebar), then a
   restart (the models trained on the sample data are loaded from the cache).
2. Interaction: AppTest on the Stroke page, models warm; for each change (λ, C, a bound) the median over
   ``--repeats`` changes of (a) the whole page rerun on the server and (b) the time to compute every suggestion
   on the page (NNFB and the chosen baselines on that stroke; the page's own "Server time" metric).
Prints a Markdown summary for BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.browser.dashboard import CHROMIUM, CHROMIUM_ARGS, start_dashboard, stop, wait_healthy  # noqa: E402


def cold_start(model_cache: Path) -> dict[str, float]:
    from playwright.sync_api import sync_playwright

    env = {k: v for k, v in os.environ.items() if k != "NNFB_APP_TRAIN_ROWS"}
    env["PYTHONPATH"] = str(ROOT)
    env["NNFB_MODEL_CACHE"] = str(model_cache)
    started = time.perf_counter()
    server, url = start_dashboard(env)
    try:
        if not wait_healthy(server, url, timeout=120):
            raise RuntimeError("streamlit did not start")
        healthy = time.perf_counter() - started
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1500, "height": 1100})
            page.goto(f"{url}/stroke")
            # NNFB's suggestion is on screen with its outcome box: success, warning (not enough) or info.
            page.locator(
                '[data-testid="stAlertContentSuccess"], [data-testid="stAlertContentWarning"], '
                '[data-testid="stAlertContentInfo"]'
            ).first.wait_for(timeout=180_000)
            shown = time.perf_counter() - started
            caption = page.locator('[data-testid="stSidebar"]').get_by_text(re.compile(r"trained on")).inner_text()
            browser.close()
    finally:
        stop(server)
    trained = re.search(r"in (\d+) s", caption)
    strokes = re.search(r"trained on ([\d,]+) strokes", caption)
    return {
        "server_healthy_s": healthy,
        "suggestion_shown_s": shown,
        "training_s": float(trained.group(1)) if trained else float("nan"),
        "training_strokes": float(strokes.group(1).replace(",", "")) if strokes else float("nan"),
    }


def interaction(repeats: int) -> dict[str, dict[str, float]]:
    import torch
    from streamlit.testing.v1 import AppTest

    torch.set_num_threads(1)
    os.environ.setdefault("NNFB_MODEL_CACHE", "off")  # warm models in memory only: nothing written to the home folder
    at = AppTest.from_file(str(ROOT / "app.py"), default_timeout=300)
    at.switch_page("pages/stroke.py")
    at.run()
    assert not at.exception, at.exception

    from ui import cache

    def server_ms() -> tuple[float, float]:
        metric = next(m for m in at.metric if m.label == "Server time for the suggestions")
        nnfb = re.search(r"NNFB's took (\d+) ms", metric.help or "")
        return float(metric.value.split()[0]), float(nnfb.group(1)) if nnfb else float("nan")

    def timed(change) -> tuple[float, float, float]:
        cache._feedback_one.clear()  # every change computes afresh, as a value never used before would
        began = time.perf_counter()
        change()
        at.run()
        assert not at.exception, at.exception
        return ((time.perf_counter() - began) * 1000.0, *server_ms())

    lambdas = [0.1, 0.2, 0.5, 0.02, 0.01, 0.005, 0.002, 1.0, 2.0, 0.001, 0.0]
    results: dict[str, list[tuple[float, float, float]]] = {"λ": [], "C (1 ↔ 2)": [], "bound": []}
    for i in range(repeats):
        lam = lambdas[i % len(lambdas)]
        results["λ"].append(timed(lambda lam=lam: at.select_slider(key="nnfb.lam").set_value(lam)))
    for i in range(repeats):
        c = 2 if i % 2 == 0 else 1
        results["C (1 ↔ 2)"].append(timed(lambda c=c: at.number_input(key="nnfb.max_changes").set_value(c)))
    at.number_input(key="nnfb.max_changes").set_value(1).run()
    for i in range(repeats):
        upper = 1.5 - 0.05 * (i + 1)

        def bound(upper=upper):
            at.session_state["nnfb.bounds"] = {"drill_force": (None, upper)}

        results["bound"].append(timed(bound))
    return {
        name: {
            "page_ms": statistics.median(v[0] for v in values),
            "suggestions_ms": statistics.median(v[1] for v in values),
            "max_suggestions_ms": max(v[1] for v in values),
            "nnfb_ms": statistics.median(v[2] for v in values),
        }
        for name, values in results.items()
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--skip-browser", action="store_true")
    args = parser.parse_args()
    load = os.getloadavg()
    print(f"load average before: {load[0]:.1f} (1 min) on {os.cpu_count()} cores")
    if not args.skip_browser:
        import tempfile

        with tempfile.TemporaryDirectory() as cache:
            for label in ("first start (models train)", "restart (models from the cache)"):
                cold = cold_start(Path(cache))
                print(
                    f"cold start, {label}: server healthy after {cold['server_healthy_s']:.1f} s; NNFB's suggestion "
                    f"on screen after {cold['suggestion_shown_s']:.1f} s (models trained on "
                    f"{cold['training_strokes']:,.0f} strokes in {cold['training_s']:.0f} s)"
                )
    os.environ.setdefault("NNFB_APP_TRAIN_ROWS", "10000")  # the default model size
    print(
        "| change | NNFB's new suggestion (median) | all suggestions on the page: NNFB + RR, RI, SV, ILP "
        "(median / max) | whole Stroke page rerun (median) |"
    )
    print("|---|---|---|---|")
    for name, row in interaction(args.repeats).items():
        print(
            f"| {name} | {row['nnfb_ms']:.0f} ms | {row['suggestions_ms']:.0f} ms / {row['max_suggestions_ms']:.0f} ms "
            f"| {row['page_ms']:.0f} ms |"
        )
    print(f"load average after: {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
