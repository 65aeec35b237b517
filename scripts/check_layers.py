#!/usr/bin/env python3
"""Checks that crates depend only on the layers ARCHITECTURE.md allows.

Layers, lowest first: model < formats, media, quality < store < app; support (test builders) may be used by
any crate's tests but by no library. A crate may depend on crates of its own layer only where
listed in SAME_LAYER_OK.
"""
import json
import subprocess
import sys

ALLOWED = {  # layer -> layers it may depend on (normal dependencies)
    "model": set(),
    "formats": {"model"},
    "media": {"model"},  # decoding pixels (roboqc_pixels): beside formats, used by the app
    "quality": {"model"},
    "store": {"model", "quality"},
    "app": {"model", "formats", "media", "quality", "store"},
    "support": {"model"},
}
SAME_LAYER_OK = {("roboqc_formats", "roboqc_lerobot"), ("roboqc_formats", "roboqc_hdf5"), ("roboqc_formats", "roboqc_rlds"), ("roboqc_formats", "roboqc_rosbag"), ("roboqc_report", "roboqc_checks")}

meta = json.loads(subprocess.check_output(["cargo", "metadata", "--format-version", "1", "--no-deps"]))
layer_of = {}
for package in meta["packages"]:
    parts = package["manifest_path"].split("/crates/")[-1].split("/")
    layer_of[package["name"]] = parts[0]
errors = []
for package in meta["packages"]:
    name, layer = package["name"], layer_of[package["name"]]
    for dep in package["dependencies"]:
        target = dep["name"]
        if target not in layer_of:
            continue
        kind = dep.get("kind")
        dep_layer = layer_of[target]
        if kind == "dev":
            continue  # tests may use anything, including support
        if dep_layer == layer and (name, target) in SAME_LAYER_OK:
            continue
        if dep_layer not in ALLOWED[layer]:
            errors.append(f"{name} ({layer}) must not depend on {target} ({dep_layer})")
if errors:
    print("layer rules broken (see ARCHITECTURE.md):\n  " + "\n  ".join(errors), file=sys.stderr)
    sys.exit(1)
print(f"layer rules hold for {len(layer_of)} crates", file=sys.stderr)
