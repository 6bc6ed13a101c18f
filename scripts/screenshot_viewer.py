#!/usr/bin/env python3
"""Render a recording in the real Rerun viewer, headless, and write a PNG.

    python scripts/screenshot_viewer.py RUN.rrd OUT.png [--step K] [--size 1600x1000] [--max-width PX]

Runs the ``rerun`` binary bundled with rerun-sdk under Xvfb with software Vulkan (Mesa's
lavapipe) and uses the viewer's own ``--screenshot-to``. Needs Debian's ``xvfb`` and
``mesa-vulkan-drivers`` (``apt-get install -y xvfb mesa-vulkan-drivers``).

With ``--step K`` the recording is first cut at the end of real step ``K`` (with
``rerun rrd split`` on the ``sim`` timeline), so the viewer, following the end of the data,
shows step K's tree, its Q traces and the decision log up to K. The layout is the
recorder's default blueprint, sent alongside as an ``.rbl`` file.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

LAVAPIPE_ICD = "/usr/share/vulkan/icd.d/lvp_icd.x86_64.json"


def _fail(msg: str) -> None:
    print(f"screenshot_viewer: {msg}", file=sys.stderr)
    sys.exit(2)


def step_end_sim(path: Path, step: int) -> tuple[int, int]:
    """(sim time at the end of real step ``step``, simulations of that step's search)."""
    from arlkit_viewer.readback import read_recording

    rows = read_recording(path)
    decisions = [r for r in rows.get("/decisions", []) if "step" in r]
    hit = [r for r in decisions if r["step"] == step]
    if not hit:
        last = max((r["step"] for r in decisions), default=None)
        _fail(f"{path} has no step {step} (last recorded step: {last})")
    end = int(hit[-1]["sim"])
    prev = [int(r["sim"]) for r in decisions if r["step"] == step - 1]
    return end, end - (prev[-1] if prev else 0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("recording", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--step", type=int, default=None, help="show the run as it was at the end of this real step")
    ap.add_argument("--size", default="1600x1000", help="viewer window size in points (default 1600x1000)")
    ap.add_argument("--max-width", type=int, default=None,
                    help="downscale the PNG to at most this many pixels wide (needs Pillow)")
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds to wait for the viewer (default 300)")
    args = ap.parse_args(argv)

    if not args.recording.exists():
        _fail(f"no such recording: {args.recording}")
    if shutil.which("xvfb-run") is None:
        _fail("xvfb-run not found: apt-get install -y xvfb mesa-vulkan-drivers")
    if not os.path.exists(LAVAPIPE_ICD):
        _fail(f"{LAVAPIPE_ICD} not found (software Vulkan): apt-get install -y mesa-vulkan-drivers")

    from arlkit_viewer.cli import rerun_binary
    from arlkit_viewer.recorder import APPLICATION_ID, default_blueprint

    with tempfile.TemporaryDirectory(prefix="arlkit-shot-") as tmp:
        tmp = Path(tmp)
        rec_path = args.recording.resolve()
        sims = None
        if args.step is not None:
            end, sims = step_end_sim(rec_path, args.step)
            subprocess.run([rerun_binary(), "rrd", "split", "--output-dir", str(tmp), "--timeline", "sim",
                            "--time", str(end + 1), str(rec_path)], check=True, capture_output=True)
            parts = sorted(p for p in tmp.glob("*.rrd"))
            first = [p for p in parts if p.name.endswith(f"__{end + 1}.rrd")]
            if not first:
                _fail(f"rerun rrd split did not write the expected part: {[p.name for p in parts]}")
            rec_path = first[0]
        else:
            from arlkit_viewer.readback import read_recording

            d = [r for r in read_recording(rec_path).get("/decisions", []) if "step" in r]
            if len(d) >= 2:
                sims = int(d[1]["sim"]) - int(d[0]["sim"])
            elif d:
                sims = int(d[0]["sim"])
        bp = default_blueprint(sims_per_step=sims, collapse_side_panels=True)
        rbl = tmp / "layout.rbl"
        bp.save(APPLICATION_ID, str(rbl))
        out = args.out.resolve()
        out.parent.mkdir(parents=True, exist_ok=True)
        if out.exists():
            out.unlink()
        env = dict(os.environ, VK_ICD_FILENAMES=LAVAPIPE_ICD, WGPU_BACKEND="vulkan",
                   XDG_RUNTIME_DIR=os.environ.get("XDG_RUNTIME_DIR") or str(tmp))
        w, h = (int(x) for x in args.size.lower().split("x"))
        cmd = ["xvfb-run", "-a", "-s", f"-screen 0 {w + 64}x{h + 64}x24", rerun_binary(),
               "--bind", "127.0.0.1", "--port", "auto", "--window-size", f"{w}x{h}",
               "--screenshot-to", str(out), str(rec_path), str(rbl)]
        print("running:", " ".join(cmd), file=sys.stderr)
        try:
            p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=args.timeout)
        except subprocess.TimeoutExpired:
            _fail(f"the viewer did not finish within {args.timeout:g}s")
        if p.returncode != 0 or not out.exists():
            sys.stderr.write(p.stderr[-3000:])
            _fail(f"the viewer exited with {p.returncode} and no screenshot")
    if args.max_width:
        from PIL import Image

        img = Image.open(out)
        if img.width > args.max_width:
            img = img.resize((args.max_width, round(img.height * args.max_width / img.width)), Image.LANCZOS)
            img.save(out, optimize=True)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
