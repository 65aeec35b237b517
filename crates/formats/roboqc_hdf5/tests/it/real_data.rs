//! Opt-in tests on real files: set `ROBOQC_REAL_DATA_DIR` to a folder laid out like
//! `shared/data/real` (its README lists the facts asserted here).

use std::path::PathBuf;
use std::time::Instant;

use roboqc_hdf5::Hdf5Dataset;
use roboqc_model::{ChannelRef, ColumnKind, ReadOptions, TimeProvenance};

use crate::{kinds, numeric, stream_names};

fn real_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("ROBOQC_REAL_DATA_DIR").map(PathBuf::from);
    if dir.is_none() {
        eprintln!("skipped: set ROBOQC_REAL_DATA_DIR to run the real-data tests");
    }
    dir
}

/// One robosuite demo file: (file, first demo number, lengths, action dims, states dims,
/// whether the file records its control rate).
type RobosuiteFile = (&'static str, u32, &'static [usize], usize, usize, bool);

const ROBOSUITE: &[RobosuiteFile] = &[
    ("v1.0.1/door/panda/demo.hdf5", 1, &[261], 7, 23, false),
    ("v1.0.1/lift/panda/demo.hdf5", 1, &[412], 7, 32, false),
    (
        "v1.0.1/nut-assembly/panda/demo.hdf5",
        1,
        &[1036],
        7,
        45,
        false,
    ),
    (
        "v1.0.1/pick-place/panda/demo.hdf5",
        1,
        &[1482],
        7,
        71,
        false,
    ),
    ("v1.0.1/stack/panda/demo.hdf5", 1, &[532], 7, 45, false),
    ("v1.0.1/wipe/panda/demo.hdf5", 1, &[174], 6, 15, false),
    ("v1.4.1/lift/demo.hdf5", 1, &[482, 510, 392], 7, 32, false),
    (
        "v1.4.1/handover/panda_panda/demo.hdf5",
        0,
        &[641, 522, 376, 307, 253, 247, 429],
        14,
        50,
        true,
    ),
];

#[test]
fn robosuite_demos_open_with_their_lengths_and_rate() {
    let Some(dir) = real_dir() else { return };
    let started = Instant::now();
    let mut steps = 0;
    for &(file, first, lengths, action_dims, state_dims, rate_recorded) in ROBOSUITE {
        let path = dir.join("robosuite_demos").join(file);
        let dataset = Hdf5Dataset::open(&path, &ReadOptions::default())
            .unwrap_or_else(|error| panic!("{error}"));
        assert_eq!(dataset.format().version, "robosuite", "{file}");
        let ids: Vec<String> = dataset.entries().iter().map(|e| e.id.clone()).collect();
        let expected: Vec<String> = (0..lengths.len())
            .map(|i| format!("demo_{}", first as usize + i))
            .collect();
        assert_eq!(ids, expected, "{file}");
        for (entry, &length) in dataset.entries().iter().zip(lengths) {
            assert_eq!(
                entry.declared_length,
                Some(length as u64),
                "{file} {}",
                entry.id
            );
            let episode = dataset.read_episode(entry).unwrap();
            let actions = numeric(&episode, "actions");
            assert_eq!(
                (actions.rows(), actions.dims()),
                (length, action_dims),
                "{file}"
            );
            assert_eq!(numeric(&episode, "states").dims(), state_dims, "{file}");
            assert_robosuite_kinds(file, &episode, action_dims);
            // Every file says or implies 20 Hz: handover's env_args has control_freq 20; the
            // others record no rate, so robosuite's default is assumed and said so.
            assert_eq!(episode.meta.fps, Some(20.0), "{file}");
            let assumed = episode.meta.extra.get("fps_assumed").map(String::as_str);
            if rate_recorded {
                assert_eq!(assumed, None, "{file}");
                assert_eq!(
                    episode.meta.extra.get("fps_source").map(String::as_str),
                    Some("env_args env_kwargs.control_freq")
                );
            } else {
                assert_eq!(assumed, Some("20"), "{file}");
            }
            let ts = &episode.stream("actions").unwrap().timestamps;
            assert_eq!(ts.provenance, TimeProvenance::Nominal);
            assert_eq!(ts.nanos.get(1), Some(&50_000_000));
            let grippers: Vec<ChannelRef> = match action_dims {
                7 => vec![ChannelRef::columns("actions", vec![6])],
                14 => vec![
                    ChannelRef::columns("actions", vec![6]),
                    ChannelRef::columns("actions", vec![13]),
                ],
                _ => Vec::new(),
            };
            assert_eq!(episode.roles.grippers, grippers, "{file}");
            assert_eq!(
                episode
                    .meta
                    .robot_type
                    .as_deref()
                    .map(|r| r.starts_with("Panda")),
                Some(true)
            );
            assert!(
                episode.read_issues.is_empty(),
                "{file}: {:?}",
                episode.read_issues
            );
            if rate_recorded {
                // Handover's per-step tables are streams; the teleop-rate side tables are not.
                assert!(episode.stream("policy_acting").is_some());
                assert_eq!(numeric(&episode, "interventions").dims(), 1);
                let unaligned = episode.meta.extra.get("unaligned_datasets").unwrap();
                assert!(unaligned.contains("user_info/0/timestamp"), "{unaligned}");
                assert_eq!(
                    episode.meta.extra.get("declared_total").map(String::as_str),
                    Some("2775")
                );
                assert_eq!(
                    episode.declared.length.as_ref().map(|(n, _)| *n),
                    Some(length as u64)
                );
            }
            steps += length;
        }
    }
    eprintln!(
        "read {} robosuite files, {steps} steps, in {:.2?}",
        ROBOSUITE.len(),
        started.elapsed()
    );
}

/// Every robosuite file's controller is `OSC_POSE` with deltas (`env_info` / `env_args` say
/// so): deltas, then one gripper command per arm; the v1.0.1 files' `joint_torques` are joint
/// efforts.
fn assert_robosuite_kinds(file: &str, episode: &roboqc_model::Episode, action_dims: usize) {
    let action_kinds = kinds(episode, "actions");
    let grippers: Vec<usize> = (0..action_dims)
        .filter(|&dim| action_kinds[dim] == ColumnKind::GripperCommand)
        .collect();
    let expected: &[usize] = match action_dims {
        7 => &[6],
        14 => &[6, 13],
        _ => &[],
    };
    assert_eq!(grippers, expected, "{file}");
    assert!(
        action_kinds
            .iter()
            .all(|&k| matches!(k, ColumnKind::DeltaAction | ColumnKind::GripperCommand)),
        "{file}: {action_kinds:?}"
    );
    assert_eq!(
        episode
            .meta
            .extra
            .get("action_convention")
            .map(|text| text.starts_with("delta (OSC_POSE, ")),
        Some(true),
        "{file}"
    );
    if file.starts_with("v1.0.1/") {
        assert!(
            kinds(episode, "joint_torques")
                .iter()
                .all(|&k| k == ColumnKind::JointEffort),
            "{file}"
        );
    }
}

#[test]
fn robosuite_folder_one_level_down_is_a_dataset() {
    let Some(dir) = real_dir() else { return };
    let lift = dir.join("robosuite_demos/v1.0.1/lift");
    assert!(Hdf5Dataset::looks_like(&lift));
    let dataset = Hdf5Dataset::open(&lift, &ReadOptions::default()).unwrap();
    let ids: Vec<&str> = dataset.entries().iter().map(|e| e.id.as_str()).collect();
    assert_eq!(ids, ["panda/demo.hdf5:demo_1"]);
    let episode = dataset.read_episode(&dataset.entries()[0]).unwrap();
    assert_eq!(episode.meta.dataset, "lift");
    assert_eq!(numeric(&episode, "actions").rows(), 412);
}

#[test]
fn danny_xarm_file_reads_as_generic() {
    let Some(dir) = real_dir() else { return };
    let path = dir.join("danny_xarm_teleop_hdf5/episode_0.hdf5");
    let dataset = Hdf5Dataset::open(&path, &ReadOptions::default()).unwrap();
    assert_eq!(dataset.format().version, "generic");
    let episode = dataset.read_episode(&dataset.entries()[0]).unwrap();
    assert!(episode.read_issues.is_empty(), "{:?}", episode.read_issues);
    let names = stream_names(&episode);
    assert_eq!(
        names,
        [
            "end_position",
            "gripper_state",
            "step",
            "transformed_hand_coords",
            "transformed_hand_frames"
        ]
    );
    assert_eq!(numeric(&episode, "end_position").dims(), 6);
    assert_eq!(numeric(&episode, "transformed_hand_coords").dims(), 72);
    assert_eq!(numeric(&episode, "step").rows(), 158);
    let ts = &episode.stream("end_position").unwrap().timestamps;
    assert_eq!(ts.len(), 158);
    assert_eq!(ts.provenance, TimeProvenance::Recorded);
    // The timestamps are Unix seconds stored as float32: at 1.7e9 s the float32 spacing is
    // 128 s, so all 158 collapse to one value. The reader keeps them as they are (a check
    // must flag them) and says which unit it assumed.
    assert!(ts.nanos.windows(2).all(|pair| pair[0] == pair[1]));
    let unit = episode.meta.extra.get("timestamp_unit").unwrap();
    assert!(unit.starts_with("s (") && unit.contains("epoch"), "{unit}");
    assert_eq!(
        episode
            .meta
            .extra
            .get("timestamps_dtype")
            .map(String::as_str),
        Some("float32")
    );
    assert_eq!(
        episode.meta.fps, None,
        "no positive step, no configured rate"
    );
    assert_eq!(episode.roles.grippers, [ChannelRef::whole("gripper_state")]);
}

#[test]
fn read_every_real_hdf5_file() {
    let Some(dir) = real_dir() else { return };
    let started = Instant::now();
    let mut episodes = 0;
    for folder in ["robosuite_demos", "danny_xarm_teleop_hdf5"] {
        let mut files = Vec::new();
        collect(&dir.join(folder), &mut files);
        for file in files {
            let dataset = Hdf5Dataset::open(&file, &ReadOptions::default()).unwrap();
            for entry in dataset.entries() {
                dataset.read_episode(entry).unwrap();
                episodes += 1;
            }
        }
    }
    assert_eq!(episodes, 6 + 3 + 7 + 1);
    eprintln!(
        "read all real HDF5 files ({episodes} episodes) in {:.2?}",
        started.elapsed()
    );
}

#[test]
fn real_files_read_the_same_through_workers() {
    let Some(dir) = real_dir() else { return };
    let workers = roboqc_hdf5::Workers {
        program: PathBuf::from(env!("CARGO_BIN_EXE_roboqc_hdf5_worker")),
        args: Vec::new(),
        count: Some(2),
        budget: std::time::Duration::from_mins(1),
    };
    for folder in ["robosuite_demos", "danny_xarm_teleop_hdf5"] {
        let path = dir.join(folder);
        let options = ReadOptions::default();
        let local = Hdf5Dataset::open_with(&path, &options, None).unwrap();
        let remote = Hdf5Dataset::open_with(&path, &options, Some(workers.clone())).unwrap();
        assert_eq!(remote.entries(), local.entries(), "{folder}");
        for entry in local.entries() {
            assert_eq!(
                format!("{:?}", remote.read_episode(entry)),
                format!("{:?}", local.read_episode(entry)),
                "{folder} {}",
                entry.id
            );
        }
    }
}

fn collect(dir: &std::path::Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut paths: Vec<PathBuf> = entries.filter_map(Result::ok).map(|e| e.path()).collect();
    paths.sort();
    for path in paths {
        if path.is_dir() {
            collect(&path, out);
        } else if path.extension().is_some_and(|ext| ext == "hdf5") {
            out.push(path);
        }
    }
}
