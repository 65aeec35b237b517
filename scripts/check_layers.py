#!/usr/bin/env python3
"""Checks that crates depend only on what ARCHITECTURE.md allows (normal dependencies).

Each crate may depend on the crates listed for it (and, through them, on what they may).
Tests (dev-dependencies) may use anything, including the support crates; no library may
depend on a support crate. A new crate must be added here, or this check fails.
"""
import json
import subprocess
import sys

FORMATS = {"roboqc_lerobot", "roboqc_hdf5", "roboqc_rlds", "roboqc_rosbag"}
ALLOWED = {  # crate -> the roboqc crates it may depend on
    "roboqc_model": set(),
    # formats: one crate per format family, and the dispatching crate over them
    # opening only regular files inside a dataset, for every reader
    "roboqc_files": set(),
    **{name: {"roboqc_model", "roboqc_files"} for name in FORMATS},
    "roboqc_formats": {"roboqc_model"} | FORMATS,
    # media: decoding pixels, beside the formats (frames inside containers come through the
    # model's FrameReader contract, not through the format crates)
    "roboqc_pixels": {"roboqc_model"},
    # quality: what a finding is; the checks; the report's renderings
    "roboqc_findings": {"roboqc_model"},
    "roboqc_checks": {"roboqc_model", "roboqc_findings"},
    "roboqc_report": {"roboqc_model", "roboqc_findings"},
    # store: the quality database
    "roboqc_store": {"roboqc_model", "roboqc_findings"},
    # pipeline: read -> check -> store, shared by every command that checks episodes
    "roboqc_pipeline": {"roboqc_model", "roboqc_findings", "roboqc_formats", "roboqc_pixels",
                        "roboqc_checks", "roboqc_report", "roboqc_store"},
    # app: arguments, rendering, exit codes; and roboqc_hdf5 for its worker-process entry
    # (`roboqc __hdf5-worker` is this binary re-executed)
    "roboqc": {"roboqc_model", "roboqc_findings", "roboqc_formats", "roboqc_pixels",
               "roboqc_checks", "roboqc_report", "roboqc_store", "roboqc_pipeline",
               "roboqc_hdf5"},
    # support: test builders, used only as dev-dependencies
    "roboqc_testkit": {"roboqc_model"},
}

meta = json.loads(subprocess.check_output(["cargo", "metadata", "--format-version", "1", "--no-deps"]))
ours = {package["name"] for package in meta["packages"]}
errors = []
for package in meta["packages"]:
    name = package["name"]
    if name not in ALLOWED:
        errors.append(f"{name} is not in scripts/check_layers.py: say what it may depend on")
        continue
    for dep in package["dependencies"]:
        target = dep["name"]
        if target not in ours or dep.get("kind") == "dev":
            continue  # tests may use anything, including support
        if target not in ALLOWED[name]:
            errors.append(f"{name} must not depend on {target}")
if errors:
    print("layer rules broken (see ARCHITECTURE.md):\n  " + "\n  ".join(errors), file=sys.stderr)
    sys.exit(1)
print(f"layer rules hold for {len(ours)} crates", file=sys.stderr)
