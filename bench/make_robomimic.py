#!/usr/bin/env python3
"""Writes a robomimic-layout HDF5 file for bench/hdf5.sh, with h5py and NumPy.

    make_robomimic.py OUT.hdf5 [--demos 2000] [--seed 0]

The layout is robomimic's image dataset (what `dataset_states_to_obs.py` writes): `data`
with `total` and `env_args` (Lift, Panda, OSC_POSE deltas at 20 Hz), `data/demo_N` with
`num_samples`, `actions` [T, 7], `rewards`, `dones`, `states` [T, 32], `obs/*` and `next_obs/*`
(robot0 eef pos/quat/velocities, joint pos/cos/sin/vel, gripper qpos/qvel, object [T, 10],
and an 84x84 RGB `agentview_image`, uncompressed as robomimic writes it by default), and
`mask/train` / `mask/valid` (90 / 10 %). Demos are 15-25 steps; with 2,000 demos the file is
about 1.7 GB (the images of `obs` and `next_obs`), nearly all of it images, which roboqc must not read (pixels are decoded later,
and only when a pixel check asks).
"""
import argparse
import json
import os

import h5py
import numpy as np


def image(t, shift):
    """[t, 84, 84, 3] uint8 frames of a moving gradient (cheap to make; never read by roboqc)."""
    y = np.arange(84, dtype=np.uint16)[None, :, None, None]
    x = np.arange(84, dtype=np.uint16)[None, None, :, None]
    c = np.arange(3, dtype=np.uint16)[None, None, None, :] * 40
    k = np.arange(t, dtype=np.uint16)[:, None, None, None] + shift
    return ((x + 2 * y + c + 3 * k) % 256).astype(np.uint8)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("--demos", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    tmp = args.out + ".tmp"
    with h5py.File(tmp, "w") as f:
        data = f.create_group("data")
        env_args = {
            "env_name": "Lift",
            "type": 1,
            "env_kwargs": {
                "robots": ["Panda"],
                "control_freq": 20,
                "controller_configs": {"type": "OSC_POSE", "control_delta": True, "kp": 150},
                "camera_names": ["agentview"],
                "camera_heights": 84,
                "camera_widths": 84,
            },
        }
        data.attrs["env_args"] = json.dumps(env_args)
        total = 0
        names = []
        for i in range(args.demos):
            t = int(rng.integers(15, 26))
            total += t
            name = f"demo_{i}"
            names.append(name)
            g = data.create_group(name)
            g.attrs["num_samples"] = t
            g.attrs["model_file"] = "<mujoco model='lift'>" + "x" * 2000 + "</mujoco>"
            steps = np.arange(t, dtype=np.float64)[:, None]
            joints = 0.1 * np.sin(0.05 * steps + np.arange(7)) + rng.normal(0, 1e-3, (t, 7))
            actions = np.clip(rng.normal(0, 0.3, (t, 7)), -1, 1)
            actions[:, 6] = np.where(steps[:, 0] > t / 2, 1.0, -1.0)
            g["actions"] = actions
            g["rewards"] = (steps[:, 0] == t - 1).astype(np.float64)
            g["dones"] = (steps[:, 0] == t - 1).astype(np.int64)
            g["states"] = rng.normal(0, 1, (t + 1, 32))[:t]
            for group_name, shift in (("obs", 0), ("next_obs", 1)):
                obs = g.create_group(group_name)
                s = steps + shift
                obs["robot0_eef_pos"] = np.hstack([0.5 + 0.001 * s, 0.01 * s, 1.0 - 0.002 * s])
                obs["robot0_eef_quat"] = np.tile([0.0, 1.0, 0.0, 0.0], (t, 1))
                obs["robot0_eef_vel_lin"] = rng.normal(0, 0.01, (t, 3))
                obs["robot0_eef_vel_ang"] = rng.normal(0, 0.01, (t, 3))
                obs["robot0_joint_pos"] = joints
                obs["robot0_joint_pos_cos"] = np.cos(joints)
                obs["robot0_joint_pos_sin"] = np.sin(joints)
                obs["robot0_joint_vel"] = np.gradient(joints, axis=0) * 20.0
                obs["robot0_gripper_qpos"] = np.hstack([0.04 - 0.0005 * s, -0.04 + 0.0005 * s])
                obs["robot0_gripper_qvel"] = np.full((t, 2), 0.01)
                obs["object"] = rng.normal(0, 0.1, (t, 10))
                obs["agentview_image"] = image(t, shift)
        data.attrs["total"] = total
        mask = f.create_group("mask")
        split = int(len(names) * 0.9)
        mask["train"] = np.array([n.encode() for n in names[:split]], dtype="S")
        mask["valid"] = np.array([n.encode() for n in names[split:]], dtype="S")
    os.replace(tmp, args.out)
    size = os.path.getsize(args.out)
    print(f"wrote {args.out}: {args.demos} demos, {total} steps, {size / 1e9:.2f} GB "
          f"(h5py {h5py.__version__}, HDF5 {h5py.version.hdf5_version}, numpy {np.__version__})")


if __name__ == "__main__":
    main()
