#!/usr/bin/env python3
"""Render a recording in the real Rerun viewer, headless, and write a PNG.

    python scripts/screenshot_viewer.py RUN.rrd OUT.png [--step K] [--size 1600x1000] [--max-width PX]

Runs the ``rerun`` binary bundled with rerun-sdk under Xvfb with software Vulkan (Mesa's
lavapipe) and uses the viewer's own ``--screenshot-to``. Needs Debian's ``xvfb`` and
``mesa-vulkan-drivers`` (``apt-get install -y xvfb mesa-vulkan-drivers``).

With ``--step K`` the recording is first cut at the end of real step ``K`` (with
``rerun rrd split`` on the ``sim`` timeline), so the viewer, following the end of the data,
shows step K's tree, its Q traces and the decision log up to K. The layout is the
recorder's default blueprint (for an ``arlkit compare`` recording, the side-by-side one),
sent alongside as an ``.rbl`` file.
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


def _runs(rows: dict) -> list[tuple[str, str]]:
    """``[(entity prefix, agent spec)]`` of the runs in a recording: one unprefixed run, or
    the ``agents/{label}`` runs of ``arlkit compare``."""
    prefixes = sorted({e.split("/")[2] for e in rows if e.startswith("/agents/") and e.count("/") >= 3})
    if not prefixes:
        return [("", "")]
    out = []
    for label in prefixes:
        spec = label
        for r in rows.get(f"/agents/{label}/run", []):
            for line in (r.get("TextDocument:text") or [""])[0].splitlines():
                if line.startswith("* agent: `"):
                    spec = line[len("* agent: `"):].rstrip("`")
        out.append((f"agents/{label}", spec))
    return out


def step_end_sim(rows: dict, step: int, prefix: str = "") -> tuple[int, int]:
    """(sim time at the end of real step ``step``, simulations of that step's search)."""
    p = f"/{prefix}/" if prefix else "/"
    decisions = [r for r in rows.get(f"{p}decisions", []) if "step" in r]
    hit = [r for r in decisions if r["step"] == step]
    if not hit:
        last = max((r["step"] for r in decisions), default=None)
        _fail(f"the recording has no step {step} (last recorded step: {last})")
    end = int(hit[-1].get("sim", 0))
    prev = [int(r.get("sim", 0)) for r in decisions if r["step"] == step - 1]
    return end, end - (prev[-1] if prev else 0)


def _stride(rows: dict, runs) -> int:
    """The compare recording's simulations per step window: step 1's first decision time
    over 1 (its runs put step t in (t * stride, ...]), from the run whose search is largest."""
    best = 0
    for prefix, _ in runs:
        for r in rows.get(f"/{prefix}/decisions", []):
            if r.get("step") == 0 and "sim" in r:
                best = max(best, int(r["sim"]))
    return max(1, best)


def prepare(recording: Path, step: int | None, tmp: Path, embed: bool = False) -> tuple[Path, Path | None]:
    """(the recording to show, the layout to show it with) in ``tmp``: with ``step``, the
    recording cut at the end of that real step; the layout is the recorder's blueprint (the
    side-by-side one for an ``arlkit compare`` recording) with its side panels folded. With
    ``embed``, the layout is inside the returned recording instead (for the web viewer)."""
    from arlkit_viewer.cli import rerun_binary
    from arlkit_viewer.readback import read_recording
    from arlkit_viewer.blueprint import compare_blueprint, default_blueprint
    from arlkit_viewer.recording_file import APPLICATION_ID

    rec_path = recording.resolve()
    rows = read_recording(rec_path)
    runs = _runs(rows)
    sims = None
    if step is not None:
        ends = [step_end_sim(rows, step, prefix) for prefix, _ in runs]
        end = max(e for e, _ in ends)
        sims = max(n for _, n in ends)
        if len(runs) > 1:  # compare: every run's step t ends by (t + 1) * stride
            stride = _stride(rows, runs)
            end, sims = (step + 1) * stride, stride
        subprocess.run([rerun_binary(), "rrd", "split", "--output-dir", str(tmp), "--timeline", "sim",
                        "--time", str(end + 1), str(rec_path)], check=True, capture_output=True)
        parts = sorted(p for p in tmp.glob("*.rrd"))
        first = [p for p in parts if p.name.endswith(f"__{end + 1}.rrd")]
        if not first:
            _fail(f"rerun rrd split did not write the expected part: {[p.name for p in parts]}")
        rec_path = first[0]
    else:
        prefix = runs[0][0]
        p = f"/{prefix}/" if prefix else "/"
        d = [r for r in rows.get(f"{p}decisions", []) if "step" in r]
        if len(runs) > 1:
            sims = _stride(rows, runs)
        elif len(d) >= 2:
            sims = int(d[1]["sim"]) - int(d[0]["sim"])
        elif d:
            sims = int(d[0]["sim"])
    if len(runs) > 1:
        bp = compare_blueprint([p for p, _ in runs], [spec for _, spec in runs], sims_per_step=sims,
                               collapse_side_panels=True)
        app = "arlkit-compare"
    else:
        bp = default_blueprint(sims_per_step=sims, collapse_side_panels=True)
        app = APPLICATION_ID
    if embed:
        return with_layout(rec_path, app, bp, tmp / "shown.rrd"), None
    rbl = tmp / "layout.rbl"
    bp.save(app, str(rbl))
    return rec_path, rbl


def with_layout(recording: Path, app: str, blueprint, out: Path) -> Path:
    """A copy of ``recording``'s data (its recording store only: the blueprint stores that
    ``rrd split`` leaves behind are empty, and a web viewer would show them) with
    ``blueprint`` as its default layout."""
    import rerun as rr
    import rerun.chunk as rc

    reader = rc.RrdReader(str(recording))
    rec = rr.RecordingStream(app, recording_id=reader.recordings()[0].recording_id)
    rec.save(str(out), default_blueprint=blueprint)
    rec.send_chunks(reader.stream(store=reader.recordings()[0]))
    rec.flush()
    rec.disconnect()
    return out


def downscale(out: Path, max_width: int | None) -> None:
    """Shrink the PNG at ``out`` to at most ``max_width`` pixels wide (needs Pillow)."""
    if not max_width:
        return
    from PIL import Image

    img = Image.open(out)
    if img.width > max_width:
        img = img.resize((max_width, round(img.height * max_width / img.width)), Image.LANCZOS)
        img.save(out, optimize=True)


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

    with tempfile.TemporaryDirectory(prefix="arlkit-shot-") as tmp:
        tmp = Path(tmp)
        rec_path, rbl = prepare(args.recording, args.step, tmp)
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
    downscale(out, args.max_width)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
