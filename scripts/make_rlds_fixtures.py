#!/usr/bin/env python3
"""Writes the tiny RLDS / TFDS fixtures of crates/formats/roboqc_rlds/tests/fixtures/.

The records are written by the PyPI `tfrecord` package's TFRecordWriter (which builds each
tf.train.Example with its own `example_pb2`, the tf.train.Example protobuf, and frames it with
crc32c), the JPEGs by Pillow; no TensorFlow. The `dataset_info.json` and `features.json` files
follow what TFDS writes for RLDS datasets (compare shared/data/real/octo_bridge_debug).

    /root/.cache/roboqc-venv/bin/pip install tfrecord protobuf pillow numpy
    /root/.cache/roboqc-venv/bin/python scripts/make_rlds_fixtures.py

Deterministic: running it twice writes the same bytes.
"""
import io
import json
import shutil
import struct
from importlib.metadata import version
from pathlib import Path

import numpy as np
from PIL import Image
from tfrecord import example_pb2
from tfrecord.writer import TFRecordWriter

OUT = Path(__file__).resolve().parent.parent / "crates/formats/roboqc_rlds/tests/fixtures"
STEPS = 6


def jpeg(seed, constant=False):
    """An 8x8 RGB JPEG; `constant` gives the same black placeholder every time."""
    if constant:
        pixels = np.zeros((8, 8, 3), dtype=np.uint8)
    else:
        rng = np.random.default_rng(seed)
        pixels = rng.integers(0, 255, (8, 8, 3), dtype=np.uint8)
    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format="JPEG", quality=90)
    return buffer.getvalue()


def tensor(shape, dtype, description):
    scalar = not shape
    return {
        "pythonClassName": "tensorflow_datasets.core.features."
        + ("scalar.Scalar" if scalar else "tensor_feature.Tensor"),
        "tensor": {"shape": {"dimensions": [str(d) for d in shape]} if shape else {}, "dtype": dtype, "encoding": "none"},
        "description": description,
    }


def image(description, size=8):
    return {
        "pythonClassName": "tensorflow_datasets.core.features.image_feature.Image",
        "image": {"shape": {"dimensions": [str(size), str(size), "3"]}, "dtype": "uint8", "encodingFormat": "jpeg"},
        "description": description,
    }


def text(description):
    return {"pythonClassName": "tensorflow_datasets.core.features.text_feature.Text", "text": {}, "description": description}


def features_json(reward_dtype="float32", image_size=8):
    step = {
        "action": tensor([4], "float32", "Robot action: 3 joint velocities, 1 gripper command."),
        "observation": {
            "pythonClassName": "tensorflow_datasets.core.features.features_dict.FeaturesDict",
            "featuresDict": {"features": {
                "state": tensor([4], "float32", "Robot state: 3 joint angles, 1 gripper opening."),
                "image_0": image("Main camera RGB observation.", image_size),
                "image_1": image("Wrist camera RGB observation.", image_size),
            }},
        },
        "is_first": tensor([], "bool", "True on first step of the episode."),
        "is_last": tensor([], "bool", "True on last step of the episode."),
        "is_terminal": tensor([], "bool", "True on last step of the episode if it is a terminal step, True for demos."),
        "reward": tensor([], reward_dtype, "Reward if provided, 1 on final step for demos."),
        "discount": tensor([], "float32", "Discount if provided, default to 1."),
        "language_instruction": text("Language Instruction."),
    }
    metadata = {
        "file_path": text("Path to the original data file."),
        "episode_id": tensor([], "int32", "ID of episode in file_path."),
        "has_image_0": tensor([], "bool", "True if image0 exists in observation, otherwise dummy value."),
        "has_image_1": tensor([], "bool", "True if image1 exists in observation, otherwise dummy value."),
        "has_language": tensor([], "bool", "True if language exists in observation, otherwise empty string."),
    }
    return {
        "pythonClassName": "tensorflow_datasets.core.features.features_dict.FeaturesDict",
        "featuresDict": {"features": {
            "steps": {
                "pythonClassName": "tensorflow_datasets.core.features.dataset_feature.Dataset",
                "sequence": {"feature": {
                    "pythonClassName": "tensorflow_datasets.core.features.features_dict.FeaturesDict",
                    "featuresDict": {"features": step},
                }, "length": "-1"},
            },
            "episode_metadata": {
                "pythonClassName": "tensorflow_datasets.core.features.features_dict.FeaturesDict",
                "featuresDict": {"features": metadata},
            },
        }},
    }


def episode(seed, *, is_first=None, is_last=None, is_terminal=None, reward=None, discount=None,
            has_image_1=False, wrist_real=False, instruction="put the cube in the bowl"):
    """One clean demo episode as a tfrecord writer datum; keyword arguments inject a defect."""
    t = np.arange(STEPS, dtype=np.float64)
    state = np.stack([np.sin(0.3 * t + seed), np.cos(0.2 * t), 0.1 * t, (t > 2).astype(float)], axis=1)
    action = np.diff(np.vstack([state, state[-1:]]), axis=0)
    action[:, 3] = (t > 1).astype(float)
    first = [1] + [0] * (STEPS - 1)
    last = [0] * (STEPS - 1) + [1]
    return {
        "steps/observation/state": (state.astype(np.float32).ravel().tolist(), "float"),
        "steps/action": (action.astype(np.float32).ravel().tolist(), "float"),
        "steps/observation/image_0": ([jpeg(seed * 100 + i) for i in range(STEPS)], "byte"),
        "steps/observation/image_1": ([jpeg(seed * 1000 + i, constant=not wrist_real) for i in range(STEPS)], "byte"),
        "steps/is_first": (first if is_first is None else is_first, "int"),
        "steps/is_last": (last if is_last is None else is_last, "int"),
        "steps/is_terminal": (last if is_terminal is None else is_terminal, "int"),
        "steps/reward": ([0.0] * (STEPS - 1) + [1.0] if reward is None else reward, "float"),
        "steps/discount": ([1.0] * (STEPS - 1) + [0.0] if discount is None else discount, "float"),
        "steps/language_instruction": ([instruction.encode()] * STEPS, "byte"),
        "episode_metadata/file_path": (f"/data/raw/demo_{seed}.npy".encode(), "byte"),
        "episode_metadata/episode_id": (seed, "int"),
        "episode_metadata/has_image_0": (1, "int"),
        "episode_metadata/has_image_1": (int(has_image_1), "int"),
        "episode_metadata/has_language": (1, "int"),
    }


_serialize = TFRecordWriter.serialize_tf_example


def _serialize_deterministic(datum):
    """The writer's own tf.train.Example, serialized with sorted map keys (protobuf's default
    map order changes from run to run, which would make the fixtures change on every run)."""
    return example_pb2.Example.FromString(_serialize(datum)).SerializeToString(deterministic=True)


TFRecordWriter.serialize_tf_example = staticmethod(_serialize_deterministic)


def write_shard(path, episodes):
    writer = TFRecordWriter(str(path))
    for datum in episodes:
        writer.write(datum)
    writer.close()


def record_spans(path):
    """(header offset, data offset, data length) of every record in a shard."""
    data = path.read_bytes()
    spans, at = [], 0
    while at < len(data):
        (length,) = struct.unpack("<Q", data[at:at + 8])
        spans.append((at, at + 12, length))
        at += 16 + length
    return spans


def dataset_info(name, splits):
    return {
        "citation": "",
        "description": "roboqc test fixture",
        "fileFormat": "tfrecord",
        "moduleName": f"{name}.{name}_dataset_builder",
        "name": name,
        "releaseNotes": {"1.0.0": "Initial release."},
        "splits": [
            {"filepathTemplate": "{DATASET}-{SPLIT}.{FILEFORMAT}-{SHARD_X_OF_Y}", "name": split,
             "numBytes": "0", "shardLengths": [str(n) for n in lengths]}
            for split, lengths in splits
        ],
        "version": "1.0.0",
    }


def write_json(path, value):
    path.write_text(json.dumps(value, indent=2, sort_keys=True) + "\n")


def clean():
    root = OUT / "clean/toy_rlds/1.0.0"
    root.mkdir(parents=True)
    write_shard(root / "toy_rlds-train.tfrecord-00000-of-00002", [episode(1), episode(2)])
    write_shard(root / "toy_rlds-train.tfrecord-00001-of-00002", [episode(3)])
    write_shard(root / "toy_rlds-val.tfrecord-00000-of-00001", [episode(4, instruction="stack the blocks")])
    write_json(root / "dataset_info.json", dataset_info("toy_rlds", [("train", [2, 1]), ("val", [1])]))
    write_json(root / "features.json", features_json())


def defects():
    root = OUT / "defects/1.0.0"
    root.mkdir(parents=True)
    # Shard 0: semantic defects the checks must find; the framing is sound.
    write_shard(root / "defects-train.tfrecord-00000-of-00003", [
        episode(10),
        # is_first on step 2 instead of 0, is_last never set, is_terminal on step 3.
        episode(11, is_first=[0, 0, 1, 0, 0, 0], is_last=[0] * STEPS, is_terminal=[0, 0, 0, 1, 0, 0]),
        # features.json declares an int32 reward: 0.5 is not one; a terminal step with discount 1.
        episode(12, reward=[0.0, 0.0, 0.5, 0.0, 0.0, 1.0], discount=[1.0] * STEPS),
        # has_image_1 is false, but the wrist camera holds six different real images.
        episode(13, wrist_real=True),
    ])
    # Shard 1: record 0 has a flipped byte inside a JPEG (data CRC fails, the protobuf still
    # decodes), record 1 a damaged length field, record 2 is sound.
    bad = root / "defects-train.tfrecord-00001-of-00003"
    write_shard(bad, [episode(20), episode(21), episode(22)])
    data = bytearray(bad.read_bytes())
    spans = record_spans(bad)
    (_, data0, len0), (header1, _, _) = spans[0], spans[1]
    data[data0 + len0 // 2] ^= 0x01
    data[header1] ^= 0xFF
    bad.write_bytes(bytes(data))
    # Shard 2: cut in the middle of its second record.
    cut = root / "defects-train.tfrecord-00002-of-00003"
    write_shard(cut, [episode(30), episode(31)])
    (_, data1, len1) = record_spans(cut)[1]
    cut.write_bytes(cut.read_bytes()[: data1 + len1 // 2])
    write_json(root / "dataset_info.json", dataset_info("defects", [("train", [4, 3, 2])]))
    write_json(root / "features.json", features_json(reward_dtype="int32"))


PIXEL_STEPS = 20


def pixel_jpeg(rng, black=False):
    """A 32x32 RGB JPEG of noise (well exposed, never frozen), or an all-black one."""
    pixels = np.zeros((32, 32, 3), dtype=np.uint8) if black else rng.integers(16, 240, (32, 32, 3), dtype=np.uint8)
    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format="JPEG", quality=90)
    return buffer.getvalue()


def pixel_episode(seed, truncate=None, black=()):
    """A 20-step episode with 32x32 frames for the pixel checks: `truncate` cuts that step's JPEG
    to half its bytes (a damaged frame), `black` steps are all black; image_1 is a declared-absent
    placeholder (`has_image_1` false, one repeated black JPEG)."""
    rng = np.random.default_rng(seed)
    frames = [pixel_jpeg(rng, black=i in black) for i in range(PIXEL_STEPS)]
    if truncate is not None:
        frames[truncate] = frames[truncate][: len(frames[truncate]) // 2]
    datum = episode(seed)
    steps = PIXEL_STEPS
    t = np.arange(steps, dtype=np.float64)
    state = np.stack([np.sin(0.3 * t + seed), np.cos(0.2 * t), 0.1 * t, (t > 2).astype(float)], axis=1)
    action = np.diff(np.vstack([state, state[-1:]]), axis=0)
    datum.update({
        "steps/observation/state": (state.astype(np.float32).ravel().tolist(), "float"),
        "steps/action": (action.astype(np.float32).ravel().tolist(), "float"),
        "steps/observation/image_0": (frames, "byte"),
        "steps/observation/image_1": ([pixel_jpeg(rng, black=True)] * steps, "byte"),
        "steps/is_first": ([1] + [0] * (steps - 1), "int"),
        "steps/is_last": ([0] * (steps - 1) + [1], "int"),
        "steps/is_terminal": ([0] * (steps - 1) + [1], "int"),
        "steps/reward": ([0.0] * (steps - 1) + [1.0], "float"),
        "steps/discount": ([1.0] * (steps - 1) + [0.0], "float"),
        "steps/language_instruction": ([b"put the cube in the bowl"] * steps, "byte"),
    })
    return datum


def pixels():
    root = OUT / "pixels/1.0.0"
    root.mkdir(parents=True)
    write_shard(root / "pixels-train.tfrecord-00000-of-00001", [
        pixel_episode(40),
        pixel_episode(41, truncate=7),
        pixel_episode(42, black=range(4, 12)),
    ])
    write_json(root / "dataset_info.json", dataset_info("pixels", [("train", [3])]))
    write_json(root / "features.json", features_json(image_size=32))


def main():
    if OUT.exists():
        shutil.rmtree(OUT)
    OUT.mkdir(parents=True)
    clean()
    defects()
    pixels()
    versions = {name: version(name) for name in ["tfrecord", "protobuf", "crc32c", "numpy", "pillow"]}
    (OUT / "README.md").write_text(README.format(
        versions=", ".join(f"{name} {v}" for name, v in versions.items())))
    print("wrote", OUT, versions)


README = """# RLDS / TFDS fixtures

Written by `scripts/make_rlds_fixtures.py` (do not edit by hand; rerun it) with {versions}
in Python, no TensorFlow: records by the `tfrecord` package's `TFRecordWriter` (tf.train.Example
from its `example_pb2`, framed with masked CRC-32C; each Example re-serialized with
`deterministic=True` so that map keys are sorted and a rerun writes the same bytes), JPEGs by
Pillow. `dataset_info.json` and `features.json` follow what TFDS writes for RLDS datasets.

Every episode has 6 steps: `observation/state` and `action` (4 floats), `observation/image_0`
(8x8 JPEGs), `observation/image_1` (a black placeholder JPEG unless said otherwise), the RLDS
flags, `reward`, `discount`, `language_instruction`, and `episode_metadata/{{file_path,
episode_id, has_image_0, has_image_1, has_language}}`.

- `clean/toy_rlds/1.0.0/`: train split in two shards (2 + 1 episodes), val split (1 episode).
  Sound demos: is_first on step 0, is_last and is_terminal on step 5, reward 1 and discount 0
  on the last step, `has_image_1` false and image_1 a repeated placeholder.
- `defects/1.0.0/` (features.json declares an `int32` reward), split train in three shards:
  - shard 0: record 0 sound; record 1 is_first on step 2, is_last never set, is_terminal on
    step 3; record 2 reward 0.5 on step 2 (not an int32) and discount 1 on the terminal step;
    record 3 `has_image_1` false but image_1 holds six distinct images.
  - shard 1: record 0 has one flipped bit inside a JPEG (data CRC mismatch, still decodes);
    record 1 has a damaged length field (its length CRC fails); record 2 is sound.
  - shard 2: cut in the middle of record 1 (truncated shard).
- `pixels/1.0.0/` (one train shard, 3 episodes of 20 steps with 32x32 JPEGs for the pixel
  checks; image_1 a declared-absent black placeholder): record 0 clean; record 1 has step 7's
  JPEG cut to half its bytes (undecodable_frames); record 2 has steps 4-11 all black
  (black_frames).
"""


if __name__ == "__main__":
    main()
