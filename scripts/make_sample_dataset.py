#!/usr/bin/env python3
"""Generate a synthetic but realistic LeRobot v2.1 dataset for roboqc.

The layout mirrors what LeRobot (codebase_version "v2.1") writes:

    DIR/meta/info.json              codebase_version, fps, features, path templates, totals
    DIR/meta/episodes.jsonl         {"episode_index", "tasks", "length", "operator", "success"}
    DIR/meta/tasks.jsonl            {"task_index", "task"}
    DIR/meta/episodes_stats.jsonl   per-episode, per-feature min/max/mean/std/count
    DIR/data/chunk-000/episode_000000.parquet        (pyarrow, one row group)
    DIR/videos/chunk-000/observation.images.{wrist,top}/episode_000000.mp4   (--videos)
    or the same frames as LeRobot `image` features: PNG bytes in the parquet, a
    struct {bytes, path} per row (--images; needs Pillow)
    DIR/robot.urdf                  6 revolute joints (+-3.0 rad) + prismatic gripper (0..0.08 m)
    DIR/DEFECTS.md                  which episode carries which injected defect (--defects)

Robot: a 6-DoF arm + parallel gripper; `observation.state` and `action` are
fixed_size_list<float32>[7] named joint_1..joint_6 (rad) + gripper (m).
Motion is minimum-jerk between random waypoints (teleop-like), 1e-4 rad sensor
noise, one grasp (gripper closes and re-opens) per episode, action = next state
+ noise.  Videos are 96x72 libx264/yuv420p at 30 fps, a moving coloured square
driven by the joint values, one frame per parquet row.

With --defects (default) one defect is injected into each of episodes 1..10
(0-based episode_index; episode 0 and episodes >= 11 are clean); see DEFECTS.md.

Deterministic for a given --seed.  Requires numpy, pyarrow and (for --videos)
ffmpeg on PATH.

    python scripts/make_sample_dataset.py --out /tmp/sample --episodes 12 --videos
"""
from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

FPS = 30
CHUNKS_SIZE = 1000
CODEBASE_VERSION = "v2.1"
ROBOT_TYPE = "roboqc_sim_6dof_arm"
JOINT_NAMES = [f"joint_{i}" for i in range(1, 7)] + ["gripper"]
DOF = len(JOINT_NAMES)
JOINT_LIMIT = 3.0  # declared in robot.urdf for joint_1..6
GRIPPER_LIMITS = (0.0, 0.08)
GRIPPER_OPEN, GRIPPER_CLOSED = 0.075, 0.012
SENSOR_NOISE = 1e-4
ACTION_NOISE = 1e-4
IDLE_NOISE = 1.5e-6  # clipped at 3 sigma -> |noise| <= 4.5e-6 (< 1e-5)
VIDEO_W, VIDEO_H = 96, 72
CAMERAS = ["observation.images.wrist", "observation.images.top"]
WRIST = CAMERAS[0]

TASKS = [
    "Pick up the red cube and place it in the bin.",
    "Pick up the blue cup and put it on the plate.",
    "Open the drawer and take out the sponge.",
]
OPERATORS = ["alice", "bob", "chen", "dana"]
DATA_PATH = "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet"
VIDEO_PATH = "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"

# defect id -> short description (episode = defect id when --defects)
DEFECTS = {
    1: "NaN run: action[:, 2] (joint_3, 0-based column 2) is NaN for rows 40-44",
    2: "wrist video has 15% fewer frames than parquet rows (frames dropped uniformly)",
    3: "gripper never moves: state and action gripper constant 0.04",
    4: "teleop glitch: joint_3 of state and action +0.6 rad for 2 frames, then back",
    5: "4 s idle at the start (values frozen, noise <= 1e-5)",
    6: 'placeholder task string "TODO" (own task_index)',
    7: "too short: 25% of the median episode length",
    8: "episodes.jsonl length is 10 rows longer than the parquet",
    9: "joint_1 driven to 3.14 rad (> +3.0 limit) and held flat for 1.5 s (saturation)",
    10: "duplicated frame_index: rows 100-104 repeat frame_index 99 (timestamps follow)",
}


# ----------------------------------------------------------------------------- motion
def min_jerk(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile 10s^3 - 15s^4 + 6s^5 for s in [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


def piecewise_min_jerk(knot_t: np.ndarray, knot_q: np.ndarray, n: int) -> np.ndarray:
    """Interpolate knots (frames, values[k, d]) with min-jerk segments -> (n, d)."""
    t = np.arange(n, dtype=np.float64)
    seg = np.clip(np.searchsorted(knot_t, t, side="right") - 1, 0, len(knot_t) - 2)
    t0, t1 = knot_t[seg], knot_t[seg + 1]
    s = min_jerk((t - t0) / np.maximum(t1 - t0, 1e-9))[:, None]
    return knot_q[seg] + (knot_q[seg + 1] - knot_q[seg]) * s


def joint_trajectory(rng: np.random.Generator, n: int) -> np.ndarray:
    """Teleop-like arm motion: min-jerk segments of 1.2-2 s between random waypoints.

    Each joint's segment amplitude is A = c * T^3 with c in [0.09, 0.14] rad/s^3,
    i.e. peak jerk 60*c ~ 5-8 rad/s^3 for every segment: the operator moves at a
    steady pace, so clean episodes have no jerk outliers (|jerk| > 10 x median).
    """
    dur = (n - 1) / FPS
    k = max(1, int(round(dur / 1.6)))
    seg = rng.uniform(1.2, 2.0, k)
    seg *= dur / seg.sum()
    q = [rng.uniform(-0.8, 0.8, 6)]
    for T in seg:
        amp = rng.uniform(0.09, 0.14, 6) * T**3 * rng.choice([-1.0, 1.0], 6)
        nxt = q[-1] + amp
        flip = np.abs(nxt) > 2.2
        nxt[flip] = q[-1][flip] - amp[flip]
        q.append(np.clip(nxt, -2.2, 2.2))
    times = np.concatenate([[0.0], np.cumsum(seg)]) * FPS
    return piecewise_min_jerk(times, np.asarray(q), n)


def gripper_trajectory(rng: np.random.Generator, n: int) -> np.ndarray:
    """Open -> close (grasp) -> open, once per episode."""
    d = 0.6 * FPS
    tc = rng.uniform(0.25, 0.40) * n
    to = rng.uniform(0.65, 0.80) * n
    t = np.array([0, tc, tc + d, to, to + d, n - 1], dtype=np.float64)
    g = np.array([GRIPPER_OPEN, GRIPPER_OPEN, GRIPPER_CLOSED, GRIPPER_CLOSED,
                  GRIPPER_OPEN, GRIPPER_OPEN])[:, None]
    return piecewise_min_jerk(t, g, n)[:, 0]


def clipped_normal(rng: np.random.Generator, shape) -> np.ndarray:
    return np.clip(rng.standard_normal(shape), -3.0, 3.0)


# ----------------------------------------------------------------------------- episodes
def make_episode(rng: np.random.Generator, n: int, defect: int | None) -> dict:
    """Return dict with state/action (float32 (n,7)), frame_index, notes."""
    notes = ""
    idle = int(4 * FPS) if defect == 5 else 0
    clean = np.empty((n, DOF))
    clean[idle:, :6] = joint_trajectory(rng, n - idle)
    clean[idle:, 6] = gripper_trajectory(rng, n - idle)
    clean[:idle] = clean[idle]
    sigma = np.full((n, DOF), SENSOR_NOISE)
    sigma[:idle] = IDLE_NOISE
    exact = np.zeros((n, DOF), dtype=bool)  # entries written without noise

    if defect == 3:
        clean[:, 6] = 0.04
        exact[:, 6] = True
    top = float(np.float32(3.14))
    sat = slice(0, 0)
    if defect == 9:
        # ramp long enough that the approach itself is not a jerk outlier (peak <= 8 rad/s^3)
        hold = int(1.5 * FPS)
        amp = top - clean[n // 2, 0]
        ramp = int(math.ceil(FPS * max(1.2, (60.0 * abs(amp) / 8.0) ** (1 / 3))))
        s = max(0, n // 2 - (2 * ramp + hold) // 2)
        h0, h1, e = s + ramp, s + ramp + hold, min(n - 1, s + 2 * ramp + hold)
        # blend weight 0 -> 1 (min-jerk), 1 while held, 1 -> 0: C2-smooth at both ends
        knot_t = np.array([0, ramp, ramp + hold, e - s], dtype=np.float64)
        w = piecewise_min_jerk(knot_t, np.array([[0.0], [1.0], [1.0], [0.0]]), e - s + 1)[:, 0]
        clean[s:e + 1, 0] += w * (top - clean[s:e + 1, 0])
        clean[h0:h1, 0] = top
        exact[h0:h1, 0] = True
        sat = slice(s, e + 1)
        notes = f"rows {h0}-{h1 - 1} held at 3.14 (ramp {s}-{e}; reading clamped at 3.14)"

    noise = clipped_normal(rng, (n, DOF)) * sigma
    noise[exact] = 0.0
    state = clean + noise
    # action = next state + small noise (last row: current state)
    nxt = np.vstack([state[1:], state[-1:]])
    nxt_sigma = np.vstack([sigma[1:], sigma[-1:]])
    nxt_exact = np.vstack([exact[1:], exact[-1:]])
    a_noise = clipped_normal(rng, (n, DOF)) * np.minimum(nxt_sigma, ACTION_NOISE)
    a_noise[nxt_exact] = 0.0
    action = nxt + a_noise
    # the joint_1 reading saturates: clamp at the value it is held at
    state[sat, 0] = np.minimum(state[sat, 0], top)
    action[sat, 0] = np.minimum(action[sat, 0], top)
    state = state.astype(np.float32)
    action = action.astype(np.float32)
    frame_index = np.arange(n, dtype=np.int64)

    if defect == 1:
        action[40:45, 2] = np.nan
        notes = "action rows 40-44, column 2 (joint_3)"
    elif defect == 4:
        g = n // 2
        state[g:g + 2, 2] += np.float32(0.6)
        action[g:g + 2, 2] += np.float32(0.6)
        notes = f"rows {g}-{g + 1}"
    elif defect == 5:
        notes = f"rows 0-{idle - 1} idle"
    elif defect == 10:
        frame_index[100:105] = 99
        notes = "rows 100-104 have frame_index 99; frame_index 100-104 missing"
    return {"state": state, "action": action, "frame_index": frame_index, "notes": notes}


# ----------------------------------------------------------------------------- stats
def _stats(x: np.ndarray, axis=0, keepdims=False) -> dict:
    """LeRobot-style stats (plain np.min/max/mean/std: NaN propagates like LeRobot)."""
    x = np.asarray(x)
    f = x.astype(np.float64)
    return {
        "min": np.min(x, axis=axis, keepdims=keepdims).tolist(),
        "max": np.max(x, axis=axis, keepdims=keepdims).tolist(),
        "mean": np.mean(f, axis=axis, keepdims=keepdims).tolist(),
        "std": np.std(f, axis=axis, keepdims=keepdims).tolist(),
        "count": [int(x.shape[0])],
    }


def image_stats(frames: np.ndarray) -> dict:
    """Per-channel stats in [0, 1] with shape (3, 1, 1), on up to 100 sampled frames."""
    idx = np.unique(np.linspace(0, len(frames) - 1, min(100, len(frames))).round().astype(int))
    x = frames[idx].reshape(-1, 3)  # channels last, contiguous
    mean = x.mean(axis=0, dtype=np.float64) / 255.0
    std = x.std(axis=0, dtype=np.float64) / 255.0
    wrap = lambda v: [[[float(c)]] for c in v]  # noqa: E731  (3, 1, 1)
    return {"min": wrap(x.min(axis=0) / 255.0), "max": wrap(x.max(axis=0) / 255.0),
            "mean": wrap(mean), "std": wrap(std), "count": [int(len(idx))]}


# ----------------------------------------------------------------------------- video
def render_frames(state: np.ndarray, camera: str, ep: int) -> np.ndarray:
    """A coloured square moving with the joints over a gradient background (n,H,W,3)."""
    n = len(state)
    q = np.nan_to_num(state.astype(np.float64))
    yy, xx = np.mgrid[0:VIDEO_H, 0:VIDEO_W]
    if camera == WRIST:
        bg = np.stack([40 + xx * 1.2, 60 + yy * 1.5, np.full_like(xx, 90)], -1)
        cx, cy = q[:, 3], q[:, 4]
        size = (10 + (GRIPPER_OPEN - q[:, 6]) * 200).astype(int)  # grows when closing
        color = np.array([230, 60 + 15 * (ep % 10), 40])
    else:
        bg = np.stack([np.full_like(xx, 70), 50 + xx * 1.0, 80 + yy * 1.8], -1)
        cx, cy = q[:, 0], q[:, 1]
        size = np.full(n, 14)
        color = np.array([50, 220, 80 + 15 * (ep % 10)])
    x0 = ((np.sin(cx) + 1) / 2 * (VIDEO_W - 24)).astype(int)[:, None, None]
    y0 = ((np.sin(cy) + 1) / 2 * (VIDEO_H - 24)).astype(int)[:, None, None]
    sz = size[:, None, None]
    mask = (xx >= x0) & (xx < x0 + sz) & (yy >= y0) & (yy < y0 + sz)
    frames = np.broadcast_to(bg, (n, VIDEO_H, VIDEO_W, 3)).copy()
    frames += (8 * np.sin(np.arange(n) / 7.0))[:, None, None, None]  # slight flicker
    frames[mask] = color
    return np.clip(frames, 0, 255).astype(np.uint8)


def start_ffmpeg(path: Path, frames: np.ndarray) -> subprocess.Popen:
    path.parent.mkdir(parents=True, exist_ok=True)
    cmd = ["ffmpeg", "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
           "-s", f"{VIDEO_W}x{VIDEO_H}", "-r", str(FPS), "-i", "-",
           "-c:v", "libx264", "-pix_fmt", "yuv420p", "-preset", "ultrafast", "-crf", "28",
           "-g", "2", "-r", str(FPS), "-threads", "1", str(path)]
    p = subprocess.Popen(cmd, stdin=subprocess.PIPE)
    buf = np.ascontiguousarray(frames).tobytes()

    def feed() -> None:
        p.stdin.write(buf)
        p.stdin.close()

    p.feeder = threading.Thread(target=feed, daemon=True)  # type: ignore[attr-defined]
    p.feeder.start()  # type: ignore[attr-defined]
    return p


# ----------------------------------------------------------------------------- files
URDF = """<?xml version="1.0"?>
<!-- Synthetic 6-DoF arm + parallel gripper matching scripts/make_sample_dataset.py -->
<robot name="{name}">
  <link name="base_link"/>
{body}</robot>
"""


def write_urdf(path: Path) -> None:
    parts, parent = [], "base_link"
    axes = ["0 0 1", "0 1 0", "0 1 0", "1 0 0", "0 1 0", "1 0 0"]
    for i in range(1, 7):
        child = f"link_{i}"
        parts.append(f'  <link name="{child}"/>\n'
                     f'  <joint name="joint_{i}" type="revolute">\n'
                     f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
                     f'    <origin xyz="0 0 0.1" rpy="0 0 0"/>\n    <axis xyz="{axes[i - 1]}"/>\n'
                     f'    <limit lower="-{JOINT_LIMIT:.1f}" upper="{JOINT_LIMIT:.1f}" '
                     f'effort="30" velocity="3.14"/>\n  </joint>\n')
        parent = child
    lo, hi = GRIPPER_LIMITS
    parts.append('  <link name="gripper_finger"/>\n'
                 '  <joint name="gripper" type="prismatic">\n'
                 f'    <parent link="{parent}"/>\n    <child link="gripper_finger"/>\n'
                 '    <origin xyz="0 0 0.05" rpy="0 0 0"/>\n    <axis xyz="0 1 0"/>\n'
                 f'    <limit lower="{lo:g}" upper="{hi:g}" effort="20" velocity="0.2"/>\n'
                 '  </joint>\n')
    path.write_text(URDF.format(name=ROBOT_TYPE, body="".join(parts)))


def hf_metadata() -> bytes:
    seq = {"feature": {"dtype": "float32", "_type": "Value"}, "length": DOF, "_type": "Sequence"}
    feats = {"observation.state": seq, "action": seq,
             "timestamp": {"dtype": "float32", "_type": "Value"}}
    for k in ("frame_index", "episode_index", "index", "task_index"):
        feats[k] = {"dtype": "int64", "_type": "Value"}
    return json.dumps({"info": {"features": feats}}).encode()


IMAGE_CELL = pa.struct([("bytes", pa.binary()), ("path", pa.string())])


def png_cells(frames: np.ndarray, ep_idx: int) -> list:
    """LeRobot `image` cells: {bytes: PNG, path} per frame, as `datasets.Image` stores them."""
    import io
    from PIL import Image
    cells = []
    for i, frame in enumerate(frames):
        buffer = io.BytesIO()
        Image.fromarray(frame).save(buffer, format="PNG")
        cells.append({"bytes": buffer.getvalue(), "path": f"frame_{ep_idx:06d}_{i:06d}.png"})
    return cells


def features(videos: bool, images: bool = False) -> dict:
    vec = {"dtype": "float32", "shape": [DOF], "names": list(JOINT_NAMES)}
    f = {"observation.state": dict(vec), "action": dict(vec)}
    if images:
        for cam in CAMERAS:
            f[cam] = {"dtype": "image", "shape": [VIDEO_H, VIDEO_W, 3],
                      "names": ["height", "width", "channels"]}
    if videos:
        for cam in CAMERAS:
            f[cam] = {
                "dtype": "video", "shape": [VIDEO_H, VIDEO_W, 3],
                "names": ["height", "width", "channels"],
                "info": {"video.height": VIDEO_H, "video.width": VIDEO_W,
                         "video.codec": "h264", "video.pix_fmt": "yuv420p",
                         "video.is_depth_map": False, "video.fps": FPS,
                         "video.channels": 3, "has_audio": False},
            }
    f["timestamp"] = {"dtype": "float32", "shape": [1], "names": None}
    for k in ("frame_index", "episode_index", "index", "task_index"):
        f[k] = {"dtype": "int64", "shape": [1], "names": None}
    return f


def write_parquet(path: Path, ep: dict, ep_idx: int, start: int, task_idx: int,
                  images: dict | None = None) -> None:
    n = len(ep["state"])
    fi = ep["frame_index"]
    vec_t = pa.list_(pa.float32(), DOF)
    cols = {
        "observation.state": pa.FixedSizeListArray.from_arrays(pa.array(ep["state"].ravel()), DOF),
        "action": pa.FixedSizeListArray.from_arrays(pa.array(ep["action"].ravel()), DOF),
        "timestamp": pa.array((fi / FPS).astype(np.float32)),
        "frame_index": pa.array(fi),
        "episode_index": pa.array(np.full(n, ep_idx, dtype=np.int64)),
        "index": pa.array(np.arange(start, start + n, dtype=np.int64)),
        "task_index": pa.array(np.full(n, task_idx, dtype=np.int64)),
    }
    schema = pa.schema([pa.field("observation.state", vec_t), pa.field("action", vec_t),
                        pa.field("timestamp", pa.float32())]
                       + [pa.field(k, pa.int64()) for k in
                          ("frame_index", "episode_index", "index", "task_index")]
                       + [pa.field(cam, IMAGE_CELL) for cam in (images or {})],
                       metadata={b"huggingface": hf_metadata()})
    for cam, cells in (images or {}).items():
        cols[cam] = pa.array(cells, type=IMAGE_CELL)
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.table(cols, schema=schema), path)


def jsonl(path: Path, rows) -> None:
    with open(path, "w") as f:
        for r in rows:
            f.write(json.dumps(r) + "\n")


# ----------------------------------------------------------------------------- main
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True, type=Path, help="output dataset directory")
    ap.add_argument("--episodes", type=int, default=12)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--videos", action=argparse.BooleanOptionalAction, default=False)
    ap.add_argument("--images", action="store_true",
                    help="store the cameras as LeRobot `image` features (PNG in the parquet)")
    ap.add_argument("--defects", action=argparse.BooleanOptionalAction, default=True)
    ap.add_argument("--length-secs", type=float, default=8.0,
                    help="mean episode length in seconds (each episode varies +-25%%)")
    ap.add_argument("--force", action="store_true", help="overwrite a non-empty --out")
    args = ap.parse_args(argv)

    out: Path = args.out
    if out.exists() and any(out.iterdir()):
        if not args.force and not (out / "meta" / "info.json").exists():
            ap.error(f"{out} exists, is not empty and is not a dataset (use --force)")
        for sub in ("data", "videos", "meta"):
            shutil.rmtree(out / sub, ignore_errors=True)
    if args.videos and shutil.which("ffmpeg") is None:
        ap.error("--videos needs ffmpeg on PATH")
    (out / "meta").mkdir(parents=True, exist_ok=True)

    rng = np.random.default_rng(args.seed)
    n_ep = args.episodes
    mean_len = args.length_secs * FPS
    lengths = np.maximum(2, np.round(mean_len * rng.uniform(0.75, 1.25, n_ep)).astype(int))

    defect_of: dict[int, int] = {}
    if args.defects:
        ids = [d for d in DEFECTS if args.videos or d != 2]
        for d in ids:
            if d < n_ep:
                defect_of[d] = d  # episode d carries defect d
        skipped = [d for d in ids if d >= n_ep]
        if skipped:
            print(f"warning: only {n_ep} episodes, defects {skipped} not injected", file=sys.stderr)
        # defect-specific minimum lengths so every defect fits in its episode
        need = {1: 60, 4: 60, 5: 12 * FPS, 9: 9 * FPS, 10: 130}  # 5: idle <= 1/3
        for ep, d in defect_of.items():
            lengths[ep] = max(lengths[ep], need.get(d, 0))
        if 7 in defect_of:
            median_others = int(np.median(np.delete(lengths, 7)))
            lengths[7] = max(10, int(round(0.25 * median_others)))

    task_list: list[str] = []
    ep_rows, stats_rows, table = [], [], []
    procs: list[subprocess.Popen] = []
    start = 0
    for ep in range(n_ep):
        defect = defect_of.get(ep)
        n = int(lengths[ep])
        data = make_episode(rng, n, defect)
        task = "TODO" if defect == 6 else TASKS[int(rng.integers(len(TASKS)))]
        if task not in task_list:
            task_list.append(task)
        t_idx = task_list.index(task)
        chunk = ep // CHUNKS_SIZE
        images = ({cam: png_cells(render_frames(data["state"], cam, ep), ep) for cam in CAMERAS}
                  if args.images else None)
        write_parquet(out / DATA_PATH.format(episode_chunk=chunk, episode_index=ep),
                      data, ep, start, t_idx, images)
        fi = data["frame_index"]
        st = {"observation.state": _stats(data["state"]), "action": _stats(data["action"])}
        if args.videos:
            for cam in CAMERAS:
                frames = render_frames(data["state"], cam, ep)
                if cam == WRIST and defect == 2:
                    m = n - int(round(0.15 * n))
                    keep = np.unique(np.linspace(0, n - 1, m).round().astype(int))
                    frames = frames[keep]
                    data["notes"] = f"{len(frames)} video frames for {n} rows"
                st[cam] = image_stats(frames)
                path = out / VIDEO_PATH.format(episode_chunk=chunk, video_key=cam, episode_index=ep)
                procs.append(start_ffmpeg(path, frames))
                while len(procs) >= 4:
                    if procs[0].wait() != 0:
                        raise SystemExit("ffmpeg failed")
                    procs.pop(0)
        st["timestamp"] = _stats((fi / FPS).astype(np.float32))
        st["frame_index"] = _stats(fi)
        st["episode_index"] = _stats(np.full(n, ep, dtype=np.int64))
        st["index"] = _stats(np.arange(start, start + n, dtype=np.int64))
        st["task_index"] = _stats(np.full(n, t_idx, dtype=np.int64))
        declared = n + 10 if defect == 8 else n
        if defect == 8:
            data["notes"] = f"declared {declared}, parquet {n}"
        if defect == 7:
            data["notes"] = f"{n} rows vs median {median_others} of the other episodes"
        ep_rows.append({"episode_index": ep, "tasks": [task], "length": declared,
                        "operator": OPERATORS[int(rng.integers(len(OPERATORS)))],
                        "success": True})
        stats_rows.append({"episode_index": ep, "stats": st})
        if defect is not None:
            table.append((ep, defect, DEFECTS[defect], data["notes"]))
        start += n
    for p in procs:
        if p.wait() != 0:
            raise SystemExit("ffmpeg failed")

    jsonl(out / "meta" / "episodes.jsonl", ep_rows)
    jsonl(out / "meta" / "tasks.jsonl",
          [{"task_index": i, "task": t} for i, t in enumerate(task_list)])
    jsonl(out / "meta" / "episodes_stats.jsonl", stats_rows)
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": ROBOT_TYPE,
        "total_episodes": n_ep,
        "total_frames": int(start),
        "total_tasks": len(task_list),
        "total_videos": n_ep * len(CAMERAS) if args.videos else 0,
        "total_chunks": max(1, math.ceil(n_ep / CHUNKS_SIZE)),
        "chunks_size": CHUNKS_SIZE,
        "fps": FPS,
        "splits": {"train": f"0:{n_ep}"},
        "data_path": DATA_PATH,
        "video_path": VIDEO_PATH if args.videos else None,
        "features": features(args.videos, args.images),
    }
    (out / "meta" / "info.json").write_text(json.dumps(info, indent=4) + "\n")
    write_urdf(out / "robot.urdf")

    defects_md = out / "DEFECTS.md"
    if table:
        lines = ["# Injected defects", "",
                 f"Generated by `scripts/make_sample_dataset.py --episodes {n_ep} --seed {args.seed}"
                 f"{' --videos' if args.videos else ''}`. Episodes not listed are clean.", "",
                 "| episode | # | defect | details |", "|---|---|---|---|"]
        lines += [f"| {e} | {d} | {desc} | {note} |" for e, d, desc, note in table]
        lines += ["", "Notes:", "",
                  "- Rows are 0-based; `action[:, 2]` is the third component (joint_3).",
                  "- Like LeRobot, episodes_stats.jsonl is computed with plain min/max/mean/std, "
                  "so the NaN episode's action stats contain bare `NaN` tokens (not strict JSON).",
                  "- info.json `total_frames` is the sum of parquet rows, so it is 10 less than "
                  "the sum of episodes.jsonl lengths when defect 8 is present.",
                  "- The saturated run can be a few rows longer than 45: readings near the hold "
                  "that noise pushes above 3.14 are clamped to 3.14 as well."]
        text = "\n".join(lines) + "\n"
        defects_md.write_text(text)
        print(f"{'episode':>7}  {'#':>2}  defect", file=sys.stderr)
        for e, d, desc, note in table:
            print(f"{e:>7}  {d:>2}  {desc}" + (f"  [{note}]" if note else ""), file=sys.stderr)
    elif defects_md.exists():
        defects_md.unlink()
    print(f"wrote {out}: {n_ep} episodes, {start} frames, {len(task_list)} tasks"
          f"{', videos' if args.videos else ''}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
