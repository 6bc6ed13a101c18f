"""The web route in a real browser (issue 13, item 5): ``scripts/screenshot_web.py`` serves a
recording with ``arlkit view --web``, loads it in headless Chromium and saves a PNG that
shows the tree. Skipped, with the reason, where Chromium is not installed."""

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rerun")
PIL = pytest.importorskip("PIL.Image")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
from screenshot_web import find_chromium  # noqa: E402

CHROMIUM = find_chromium()


@pytest.mark.slow  # a CLI run, a web server and headless Chromium
@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (apt-get install -y chromium)")
def test_the_web_viewer_shows_the_tree_in_headless_chromium(tmp_path):
    from arlkit.cli.common import load_problem_from_args
    from arlkit.registry import get_registry
    from arlkit.runner import run
    from arlkit_viewer.recorder import NO_QUERY_COLOR, PATH_COLOR, QUERY_COLOR, RerunRecorder

    rrd, png = tmp_path / "run.rrd", tmp_path / "web.png"
    run(load_problem_from_args("bandit:trials=4"), get_registry().config("agent", "bamcp++:sims=3000"), seed=0,
        observers=[RerunRecorder(rrd)])
    p = subprocess.run([sys.executable, str(ROOT / "scripts" / "screenshot_web.py"), str(rrd), str(png), "--step", "1",
                        "--size", "1200x800", "--timeout", "240"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    img = PIL.open(png).convert("RGB")
    assert img.size == (1200, 800)
    # The tree view fills the left three fifths below the top bar: its nodes are drawn in the
    # recorder's colours (orange: query edge, blue: no query, green: the chosen path).
    import numpy as np

    tree = np.asarray(img.crop((0, 60, int(0.58 * 1200), int(0.75 * 800))), dtype=np.int16)

    def near(color, tol=40):
        return int((np.abs(tree - np.asarray(color, dtype=np.int16)) <= tol).all(axis=-1).sum())

    counts = {name: near(c) for name, c in (("query", QUERY_COLOR), ("no query", NO_QUERY_COLOR),
                                             ("path", PATH_COLOR))}
    # The chosen path is a few nodes (green label text): fewer pixels, but none without it.
    assert counts["query"] >= 30 and counts["no query"] >= 30 and counts["path"] >= 5, counts
