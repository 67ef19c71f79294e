"""Dashboard latency in a real browser: cold and warm start to the first suggestion, and a λ change.

Usage (from the repository root)::

    .venv/bin/python benchmarks/bench_app.py            # the browser measurements and the server-side ones
    .venv/bin/python benchmarks/bench_app.py --skip-browser   # or --skip-server: the browser ones only

1. Start: ``streamlit run app.py`` on a free port with the default settings (sample data, default training
   subset, an empty session library of its own), Chromium opens the Stroke page, and the clock stops when NNFB's
   suggestion is on screen; from the server's launch. Twice: cold (an empty model cache: the models train; the
   training time is read from the sidebar), then warm (a restart: the models trained on the sample data are
   loaded from the cache).
2. λ in the browser (on the warm server): λ moved one step with the keyboard; the clock runs inside the page, from
   the key's event to the first frame painted after the caption "NNFB ran with λ = <new value>" (under NNFB's new
   suggestion) entered the page; every step of the grid up (values never computed before on this server), then
   back down (values computed before: cached). Also printed: the same step as Python sees it (key press → the page's
   answer back), a few ms longer.
3. Server side: AppTest on the Stroke page, models warm; for each change (λ, C, a bound) the median over
   ``--repeats`` changes of (a) the whole page rerun on the server and (b) the time to compute every suggestion
   on the page (NNFB and the chosen baselines on that stroke; the page's own "Time for the suggestions" metric).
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
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.browser.dashboard import CHROMIUM, CHROMIUM_ARGS, start_dashboard, stop, wait_healthy  # noqa: E402

SUGGESTION_SHOWN = (
    '[data-testid="stAlertContentSuccess"], [data-testid="stAlertContentWarning"], [data-testid="stAlertContentInfo"]'
)
RUN_DONE = (
    "() => !document.querySelector('[data-testid=\"stStatusWidget\"]') "
    "&& !document.querySelector('[data-testid=\"stSpinner\"]')"
)
# The λ step's clock runs inside the page. Playwright's own waits re-check the page after 0, 20, 50, 100, 100, 500 ms
# (a text shown after 180 ms is seen at ~270 ms), and their text matching competes with the page for its one main
# thread. In the page, the key's event time and the first DOM mutation that adds the new caption are exact; the next
# animation frame (the paint that shows it) is the moment an educator sees the new suggestion.
WATCH_FOR_TEXT = """needle => {
  const holds = node => (node.nodeType === 3 ? node.data : node.textContent || '').includes(needle);
  window.__nnfbKeyAt = null;
  document.addEventListener('keydown', event => { window.__nnfbKeyAt = event.timeStamp; }, {once: true, capture: true});
  window.__nnfbShown = new Promise(resolve => {
    const watcher = new MutationObserver(records => {
      for (const record of records) {
        const added = record.type === 'characterData' ? holds(record.target) : [...record.addedNodes].some(holds);
        if (added) {
          watcher.disconnect();
          const at = performance.now();
          requestAnimationFrame(() => resolve({inDom: at, painted: performance.now()}));
          return;
        }
      }
    });
    watcher.observe(document.body, {subtree: true, childList: true, characterData: true});
  });
}"""
SHOWN_AFTER_KEY = "async () => { const s = await window.__nnfbShown; return s.painted - window.__nnfbKeyAt; }"


def start_to_suggestion(model_cache: Path, library: Path, lambda_steps: bool = False) -> dict[str, Any]:
    """Launch the server, open the Stroke page, time until NNFB's suggestion shows; with ``lambda_steps`` also time
    each λ step (up the grid, then down)."""
    from playwright.sync_api import sync_playwright

    from nnfb.methods.nnfb import LAMBDA_GRID

    env = {k: v for k, v in os.environ.items() if k != "NNFB_APP_TRAIN_ROWS"}
    env.update(PYTHONPATH=str(ROOT), NNFB_MODEL_CACHE=str(model_cache), NNFB_DB=str(library))
    started = time.perf_counter()
    server, url = start_dashboard(env)
    out: dict[str, Any] = {}
    try:
        if not wait_healthy(server, url, timeout=120):
            raise RuntimeError("streamlit did not start")
        out["server_healthy_s"] = time.perf_counter() - started
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(f"{url}/stroke")
            page.locator(SUGGESTION_SHOWN).first.wait_for(timeout=300_000)
            out["suggestion_shown_s"] = time.perf_counter() - started
            caption = page.locator('[data-testid="stSidebar"]').get_by_text(re.compile(r"trained on")).inner_text()
            if lambda_steps:
                page.wait_for_function(RUN_DONE, timeout=120_000)
                page.wait_for_timeout(2000)
                slider = (
                    page.locator('[data-testid="stSidebar"] [data-testid="stSlider"]')
                    .filter(has_text="λ — preference for small changes")
                    .get_by_role("slider")
                )
                grid = list(LAMBDA_GRID)
                for key, values, name in (("ArrowRight", grid[1:], "new"), ("ArrowLeft", grid[-2::-1], "cached")):
                    times, in_page = [], []
                    for lam in values:
                        slider.focus()
                        page.evaluate(WATCH_FOR_TEXT, f"NNFB ran with λ = {lam:g} ")
                        began = time.perf_counter()
                        page.keyboard.press(key)
                        in_page.append(float(page.evaluate(SHOWN_AFTER_KEY)))  # waits inside the page: no polling
                        times.append((time.perf_counter() - began) * 1000.0)
                        page.locator(SUGGESTION_SHOWN).first.wait_for(timeout=120_000)
                        page.wait_for_function(RUN_DONE, timeout=120_000)  # the rest of the page, before the next
                        page.wait_for_timeout(500)
                    out[f"lambda_{name}_ms"] = in_page
                    out[f"lambda_{name}_roundtrip_ms"] = times
            browser.close()
    finally:
        stop(server)
    trained = re.search(r"in (\d+) s", caption)
    strokes = re.search(r"trained on ([\d,]+) strokes", caption)
    out["training_s"] = float(trained.group(1)) if trained else float("nan")
    out["training_strokes"] = float(strokes.group(1).replace(",", "")) if strokes else float("nan")
    return out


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
        metric = next(m for m in at.metric if m.label == "Time for the suggestions")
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
    parser.add_argument("--skip-browser", action="store_true", help="only the server-side measurements")
    parser.add_argument("--skip-server", action="store_true", help="only the browser measurements")
    args = parser.parse_args()
    load = os.getloadavg()
    print(f"load average before: {load[0]:.1f} (1 min) on {os.cpu_count()} cores")
    if not args.skip_browser:
        import tempfile

        with tempfile.TemporaryDirectory() as folder:
            cache, library = Path(folder) / "models", Path(folder) / "sessions.db"
            for label, steps in (
                ("cold start (empty model cache: the models train)", False),
                ("warm start (a restart: models from the cache)", True),
            ):
                run = start_to_suggestion(cache, library, lambda_steps=steps)
                print(
                    f"{label}: server healthy after {run['server_healthy_s']:.1f} s; NNFB's suggestion on screen "
                    f"after {run['suggestion_shown_s']:.1f} s (models trained on {run['training_strokes']:,.0f} "
                    f"strokes in {run['training_s']:.0f} s)"
                )
                for name in ("new", "cached"):
                    values, polled = run.get(f"lambda_{name}_ms"), run.get(f"lambda_{name}_roundtrip_ms")
                    if values and polled:
                        print(
                            f"λ one step ({name} values, {len(values)} steps) → new suggestion painted in the browser "
                            f"(key event → first frame showing it): median {statistics.median(values):.0f} ms "
                            f"(min {min(values):.0f}, max {max(values):.0f}); key press → the page's answer back in Python: "
                            f"{statistics.median(polled):.0f} ms (min {min(polled):.0f}, max {max(polled):.0f})"
                        )
        print(f"load average: {os.getloadavg()[0]:.1f} (1 min)")
    if args.skip_server:
        return 0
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
