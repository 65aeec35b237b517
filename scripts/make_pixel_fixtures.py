#!/usr/bin/env python3
"""Writes the pixel-check fixtures in crates/media/roboqc_pixels/tests/fixtures/.

Videos are encoded by the ffmpeg CLI (libx264, libsvtav1, libx265, mpeg4) from frames rendered
here with NumPy; still images are written by Pillow. Every scene is deterministic (fixed seeds),
so rerunning the script reproduces the files up to encoder versions (see the README there).

    python scripts/make_pixel_fixtures.py            # into the fixtures folder
    python scripts/make_pixel_fixtures.py --out DIR  # elsewhere (the benchmark uses this)

Scenes (320x240, 30 fps, 2 s unless said):
  clean_{h264,av1,hevc,mpeg4}.mp4  textured table, a bright blob (the arm) moving, fixed camera
  blurry_h264.mp4      the clean scene through a Gaussian blur of sigma 3 (defocus)
  black_h264.mp4       lens cap: black with sensor noise of 1 grey level
  dark_h264.mp4        the clean scene at 12% brightness (under-exposed)
  frozen_h264.mp4      frames 15-59 repeat frame 15 (a stalled camera)
  shaking_h264.mp4     the clean scene shifted by 4-8 px per frame (a loose mount)
  truncated_h264.mp4   the clean scene with its index first (faststart), cut inside frame 36 of 60
  sync_{0,15,45,100}ms.mp4 + sync_trajectory.json   10 s, 160x120: the blob follows a 2-joint
                       trajectory, rendered as it was `offset` ms before each frame's time
  frame.jpg, frame.png, depth16.png (16-bit millimetres, 40% zero = invalid)
"""
import argparse
import json
import os
import subprocess
import sys

import numpy as np
from PIL import Image

FPS = 30
HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_OUT = os.path.join(HERE, "..", "crates", "media", "roboqc_pixels", "tests", "fixtures")


def background(width, height, seed=7):
    """A textured table: smoothed noise plus a few sharp-edged boxes (what blur destroys)."""
    rng = np.random.default_rng(seed)
    noise = rng.normal(0, 1, (height // 4 + 2, width // 4 + 2))
    base = np.kron(noise, np.ones((4, 4)))[:height, :width]
    img = 110 + 25 * base
    for _ in range(12):
        x, y = rng.integers(0, width - 30), rng.integers(0, height - 30)
        w, h = rng.integers(8, 30), rng.integers(8, 30)
        img[y:y + h, x:x + w] = rng.integers(30, 220)
    fine = rng.normal(0, 6, (height, width))
    return np.clip(img + fine, 0, 255)


def blob(img, cx, cy, sigma=7.0, amplitude=120.0):
    h, w = img.shape
    ys, xs = np.mgrid[0:h, 0:w]
    return np.clip(img + amplitude * np.exp(-((xs - cx) ** 2 + (ys - cy) ** 2) / (2 * sigma ** 2)), 0, 255)


def gaussian_blur(img, sigma):
    radius = int(3 * sigma)
    k = np.exp(-np.arange(-radius, radius + 1) ** 2 / (2 * sigma ** 2))
    k /= k.sum()
    padded = np.pad(img, radius, mode="edge")
    rows = np.apply_along_axis(lambda r: np.convolve(r, k, mode="valid"), 1, padded)
    return np.apply_along_axis(lambda c: np.convolve(c, k, mode="valid"), 0, rows)


def encode(frames, path, codec, extra=()):
    """Pipes grey frames (as RGB) to ffmpeg."""
    h, w = frames[0].shape
    args = {
        "h264": ["-c:v", "libx264", "-preset", "veryfast", "-crf", "23"],
        "av1": ["-c:v", "libsvtav1", "-g", "2", "-crf", "50", "-preset", "8", "-svtav1-params", "loglevel=0"],
        "hevc": ["-c:v", "libx265", "-preset", "veryfast", "-crf", "28", "-x265-params", "log-level=error"],
        "mpeg4": ["-c:v", "mpeg4", "-q:v", "5"],
    }[codec]
    cmd = ["ffmpeg", "-v", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
           "-r", str(FPS), "-i", "-", *args, *extra, "-pix_fmt", "yuv420p", path]
    raw = b"".join(np.repeat(np.clip(f, 0, 255).astype(np.uint8)[:, :, None], 3, axis=2).tobytes() for f in frames)
    subprocess.run(cmd, input=raw, check=True)


def arm_scene(n=60, width=320, height=240):
    bg = background(width, height)
    frames = []
    for i in range(n):
        s = i / max(n - 1, 1)
        frames.append(blob(bg, 60 + 200 * s, 120 + 40 * np.sin(2 * np.pi * s)))
    return frames


def minimum_jerk(s):
    s = np.clip(s, 0.0, 1.0)
    return 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5


def trajectory(t, seed=3, secs=10.0):
    """Two joints: minimum-jerk moves between random waypoints with pauses (radians)."""
    rng = np.random.default_rng(seed)
    knots, values, now, q = [], [], 0.0, np.zeros(2)
    while now < secs + 2:
        move, pause = rng.uniform(0.4, 1.2), rng.uniform(0.0, 0.6)
        target = rng.uniform(-1.0, 1.0, 2)
        knots.append((now, now + move, q.copy(), target.copy()))
        now += move + pause
        q = target
    out = np.zeros((len(t), 2))
    for k, tk in enumerate(t):
        value = knots[0][2]
        for start, end, a, b in knots:
            if tk >= start:
                value = a + (b - a) * minimum_jerk((tk - start) / (end - start))
        out[k] = value
    return out


def sync_scene(offset_ms, width=160, height=120, secs=10.0):
    bg = background(width, height, seed=11)
    times = np.arange(int(secs * FPS)) / FPS
    q = trajectory(times - offset_ms / 1000.0)
    return [blob(bg, width / 2 + 55 * q0, height / 2 + 35 * q1, sigma=5.0) for q0, q1 in q]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=DEFAULT_OUT)
    args = parser.parse_args()
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    p = lambda name: os.path.join(out, name)

    clean = arm_scene()
    for codec in ["h264", "av1", "hevc", "mpeg4"]:
        encode(clean, p(f"clean_{codec}.mp4"), codec)
    encode([gaussian_blur(f, 3.0) for f in clean], p("blurry_h264.mp4"), "h264")
    rng = np.random.default_rng(5)
    encode([np.clip(rng.normal(1, 1, clean[0].shape), 0, 255) for _ in clean], p("black_h264.mp4"), "h264")
    encode([f * 0.12 for f in clean], p("dark_h264.mp4"), "h264")
    encode(clean[:15] + [clean[15]] * 45, p("frozen_h264.mp4"), "h264")
    shifts = rng.integers(4, 9, (len(clean), 2)) * rng.choice([-1, 1], (len(clean), 2))
    encode([np.roll(clean[i], tuple(shifts[i] * (i % 2)), axis=(0, 1)) for i in range(len(clean))], p("shaking_h264.mp4"), "h264")
    # The index first (faststart), then the frames cut off in the middle of frame 36 (60% of the
    # frames; a cut at 60% of the bytes would fall inside the first frame, which holds most of
    # them): the file opens, its first frames decode, its last frames do not.
    encode(clean, p("truncated_h264.mp4"), "h264", ["-movflags", "+faststart"])
    packets = json.loads(subprocess.run(
        ["ffprobe", "-v", "error", "-select_streams", "v", "-show_entries", "packet=pos,size", "-of", "json", p("truncated_h264.mp4")],
        check=True, capture_output=True, text=True,
    ).stdout)["packets"]
    cut = packets[int(len(packets) * 0.6)]
    pos, size = int(cut["pos"]), int(cut["size"])
    data = open(p("truncated_h264.mp4"), "rb").read()
    open(p("truncated_h264.mp4"), "wb").write(data[: pos + size // 2])

    times = np.arange(int(10.0 * FPS)) / FPS
    json.dump({"fps": FPS, "joint_positions": trajectory(times).round(6).tolist()}, open(p("sync_trajectory.json"), "w"))
    for offset in [0, 15, 45, 100]:
        encode(sync_scene(offset), p(f"sync_{offset}ms.mp4"), "h264")

    frame = np.repeat(clean[10][60:180, 80:240].astype(np.uint8)[:, :, None], 3, axis=2)
    frame[:, :, 0] = np.clip(frame[:, :, 0].astype(int) + 20, 0, 255)
    Image.fromarray(frame).save(p("frame.jpg"), quality=90)
    Image.fromarray(frame).save(p("frame.png"))
    depth = (800 + 400 * np.linspace(0, 1, 160)[None, :] * np.ones((120, 1))).astype(np.uint16)
    depth[:, :64] = 0  # 40% invalid
    Image.fromarray(depth).save(p("depth16.png"))
    sizes = sorted((f, os.path.getsize(p(f))) for f in os.listdir(out) if not f.endswith(".md"))
    for name, size in sizes:
        print(f"{size:>8}  {name}", file=sys.stderr)


if __name__ == "__main__":
    main()
