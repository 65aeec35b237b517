//! Builders for test episodes: [`EpisodeBuilder::clean`] makes an episode that passes every
//! check (smooth minimum-jerk motion, a gripper that closes and opens, a camera at the table's
//! rate) when it lasts at least 5 s (shorter ones make the same strokes faster, and a 3 s
//! episode's end effector really is jerky), and each builder method injects exactly one defect, so a check's test can show the
//! clean case, the defect and the boundary. Deterministic: the "noise" is a fixed hash.
//!
//! Not for production code, and not a substitute for fixtures written by the ecosystem's own
//! tools (those live beside each format reader).

use roboqc_model::{
    ChannelRef, ColumnKind, Declared, Episode, EpisodeMetadata, FrameData, FrameSource,
    NumericData, Stream, StreamData, StreamRoles, TimeProvenance, Timestamps,
};

/// Joint columns of the built state/action (6 joints + gripper).
pub const STATE_NAMES: [&str; 7] = [
    "joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6", "gripper",
];

/// A tiny deterministic noise in [-1, 1].
pub fn noise(i: usize, salt: usize) -> f64 {
    let x = ((i as u64).wrapping_mul(6_364_136_223_846_793_005)
        ^ (salt as u64).wrapping_mul(1_442_695_040_888_963_407))
    .wrapping_add(1_013_904_223);
    let bits = (x >> 11) as f64 / (1u64 << 53) as f64;
    bits * 2.0 - 1.0
}

/// Minimum-jerk interpolation between 0 and 1 at phase `s` in [0, 1].
fn minimum_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5)
}

/// Builds one episode.
#[derive(Debug, Clone)]
pub struct EpisodeBuilder {
    /// Table rate, Hz.
    pub fps: f64,
    /// Rows in the table.
    pub rows: usize,
    /// State `[rows, 7]`.
    pub state: Vec<Vec<f64>>,
    /// Action `[rows, 7]`.
    pub action: Vec<Vec<f64>>,
    /// Table timestamps, ns.
    pub table_nanos: Vec<i64>,
    /// Table timestamp provenance.
    pub table_provenance: TimeProvenance,
    /// Frame index per row.
    pub frame_index: Vec<i64>,
    /// Cameras: name → timestamps (ns) and provenance.
    pub cameras: Vec<(String, Vec<i64>, TimeProvenance)>,
    /// End-effector positions in metres, when present.
    pub ee: Option<Vec<[f64; 3]>>,
    /// Metadata.
    pub meta: EpisodeMetadata,
    /// Declarations.
    pub declared: Declared,
    /// Column names of state and action (default [`STATE_NAMES`]).
    pub names: Vec<String>,
    /// Extra one-column streams on the table's timeline (RLDS flags, reward, discount).
    pub series: Vec<(String, Vec<f64>)>,
    /// Receipt times (ROS `log_time`) of the table rows, ns, when set.
    pub table_receipt: Option<Vec<i64>>,
    /// Receipt times of the camera frames, ns, when set.
    pub camera_receipt: Option<Vec<i64>>,
    /// Per-frame digests of the camera's encoded frames: the camera is then referenced as
    /// [`FrameSource::Record`] (as the RLDS reader does) instead of a video.
    pub camera_digests: Option<Vec<u32>>,
}

impl EpisodeBuilder {
    /// A clean episode of `secs` seconds at `fps`, with one camera `observation.images.wrist`
    /// whose frames are captured 2 ms after each table row (measured, well in sync).
    pub fn clean(secs: f64, fps: f64) -> Self {
        let rows = (secs * fps).round() as usize + 1;
        let period = 1e9 / fps;
        let table_nanos: Vec<i64> = (0..rows)
            .map(|i| (i as f64 * period).round() as i64)
            .collect();
        let state: Vec<Vec<f64>> = (0..rows)
            .map(|i| {
                let s = i as f64 / (rows - 1).max(1) as f64;
                let mut row: Vec<f64> = (0..6)
                    .map(|j| {
                        let amplitude = 0.3 + 0.1 * j as f64;
                        // Out and back: two minimum-jerk strokes.
                        let stroke = if s < 0.5 {
                            minimum_jerk(s * 2.0)
                        } else {
                            1.0 - minimum_jerk(s * 2.0 - 1.0)
                        };
                        amplitude * stroke + 1e-5 * noise(i, j)
                    })
                    .collect();
                // Gripper: open (0.08), closes in the first third, opens in the last third.
                let closing = minimum_jerk((s - 0.25) * 8.0);
                let opening = minimum_jerk((s - 0.7) * 8.0);
                row.push(0.08 - 0.07 * closing + 0.07 * opening);
                row
            })
            .collect();
        let action = (0..rows)
            .map(|i| state[(i + 1).min(rows - 1)].clone())
            .collect();
        let cameras = vec![(
            "observation.images.wrist".to_owned(),
            table_nanos.iter().map(|t| t + 2_000_000).collect(),
            TimeProvenance::Capture,
        )];
        Self {
            fps,
            rows,
            state,
            action,
            table_nanos,
            table_provenance: TimeProvenance::Capture,
            frame_index: (0..rows as i64).collect(),
            cameras,
            ee: None,
            meta: EpisodeMetadata {
                dataset: "testkit".to_owned(),
                task: Some("pick the cube".to_owned()),
                fps: Some(fps),
                ..EpisodeMetadata::default()
            },
            declared: Declared::default(),
            names: STATE_NAMES.iter().map(|s| (*s).to_owned()).collect(),
            series: Vec::new(),
            table_receipt: None,
            camera_receipt: None,
            camera_digests: None,
        }
    }

    /// Names the state/action columns as LeRobot does: `joint_1.pos`, …, `gripper.pos`.
    #[must_use]
    pub fn lerobot_names(mut self) -> Self {
        self.names = STATE_NAMES.iter().map(|s| format!("{s}.pos")).collect();
        self
    }

    /// Freezes state and action at their first row for the whole episode (nothing moves).
    #[must_use]
    pub fn frozen(mut self) -> Self {
        let first = self.state[0].clone();
        self.state = vec![first.clone(); self.rows];
        self.action = vec![first; self.rows];
        self
    }

    /// Sets every value of state and action column `dim` in `rows` to `value`.
    #[must_use]
    pub fn values(self, dim: usize, rows: std::ops::Range<usize>, value: f64) -> Self {
        self.state_values(dim, rows.clone(), value)
            .action_values(dim, rows, value)
    }

    /// Sets every value of `action` column `dim` in `rows` to `value`.
    #[must_use]
    pub fn action_values(mut self, dim: usize, rows: std::ops::Range<usize>, value: f64) -> Self {
        for row in rows {
            if let Some(r) = self.action.get_mut(row) {
                r[dim] = value;
            }
        }
        self
    }

    /// Sets every value of `state` column `dim` in `rows` to `value`.
    #[must_use]
    pub fn state_values(mut self, dim: usize, rows: std::ops::Range<usize>, value: f64) -> Self {
        for row in rows {
            if let Some(r) = self.state.get_mut(row) {
                r[dim] = value;
            }
        }
        self
    }

    /// Adds `delta` to state and action column `dim` in `rows` (a teleop glitch).
    #[must_use]
    pub fn glitch(mut self, dim: usize, rows: std::ops::Range<usize>, delta: f64) -> Self {
        for row in rows {
            for table in [&mut self.state, &mut self.action] {
                if let Some(r) = table.get_mut(row) {
                    r[dim] += delta;
                }
            }
        }
        self
    }

    /// Holds the gripper at one value for the whole episode.
    #[must_use]
    pub fn gripper_constant(mut self, value: f64) -> Self {
        for table in [&mut self.state, &mut self.action] {
            for row in table.iter_mut() {
                row[6] = value;
            }
        }
        self
    }

    /// Freezes the robot for the first `secs` seconds (idle start; the rest is shifted later).
    #[must_use]
    pub fn idle_start(mut self, secs: f64) -> Self {
        let idle_rows = (secs * self.fps).round() as usize;
        let first = self.state[0].clone();
        let mut state: Vec<Vec<f64>> = (0..idle_rows).map(|_| first.clone()).collect();
        state.extend(self.state.iter().take(self.rows - idle_rows).cloned());
        self.state = state;
        self.action = (0..self.rows)
            .map(|i| self.state[(i + 1).min(self.rows - 1)].clone())
            .collect();
        self
    }

    /// Repeats `frame_index` `value` at rows `rows` (timestamps untouched).
    #[must_use]
    pub fn frame_index_values(mut self, rows: std::ops::Range<usize>, value: i64) -> Self {
        for row in rows {
            if let Some(index) = self.frame_index.get_mut(row) {
                *index = value;
            }
        }
        self
    }

    /// Removes rows `rows` from the table entirely (a recorder that lost steps): frame indices
    /// and timestamps jump over them.
    #[must_use]
    pub fn lose_rows(mut self, rows: std::ops::Range<usize>) -> Self {
        let keep = |i: &usize| !rows.contains(i);
        let filter = |v: &Vec<Vec<f64>>| {
            v.iter()
                .enumerate()
                .filter(|(i, _)| keep(i))
                .map(|(_, r)| r.clone())
                .collect()
        };
        self.state = filter(&self.state);
        self.action = filter(&self.action);
        self.table_nanos = self
            .table_nanos
            .iter()
            .enumerate()
            .filter(|(i, _)| keep(i))
            .map(|(_, t)| *t)
            .collect();
        self.frame_index = self
            .frame_index
            .iter()
            .enumerate()
            .filter(|(i, _)| keep(i))
            .map(|(_, t)| *t)
            .collect();
        self.rows = self.state.len();
        self
    }

    /// Shifts the table timestamps of `rows` by `nanos`.
    #[must_use]
    pub fn shift_table_time(mut self, rows: std::ops::Range<usize>, nanos: i64) -> Self {
        for row in rows {
            if let Some(t) = self.table_nanos.get_mut(row) {
                *t += nanos;
            }
        }
        self
    }

    /// Replaces the camera with one whose frame `i` is at table time `i` + `offset(i)` ns.
    #[must_use]
    pub fn camera_offsets(mut self, offset: impl Fn(usize) -> i64) -> Self {
        let nanos = self
            .table_nanos
            .iter()
            .enumerate()
            .map(|(i, t)| t + offset(i))
            .collect();
        self.cameras = vec![(
            "observation.images.wrist".to_owned(),
            nanos,
            TimeProvenance::Capture,
        )];
        self
    }

    /// Keeps only the camera frames for which `keep(i)` holds (dropped frames).
    #[must_use]
    pub fn camera_keep(mut self, keep: impl Fn(usize) -> bool) -> Self {
        for camera in &mut self.cameras {
            camera.1 = camera
                .1
                .iter()
                .enumerate()
                .filter(|(i, _)| keep(*i))
                .map(|(_, t)| *t)
                .collect();
        }
        self
    }

    /// Makes every timestamp nominal (like LeRobot's `frame_index / fps`).
    #[must_use]
    pub fn nominal_timestamps(mut self) -> Self {
        self.table_provenance = TimeProvenance::Nominal;
        self.table_nanos = Timestamps::nominal(self.rows, self.fps).nanos;
        for camera in &mut self.cameras {
            camera.1 = Timestamps::nominal(camera.1.len(), self.fps).nanos;
            camera.2 = TimeProvenance::Nominal;
        }
        self
    }

    /// Adds an end-effector position stream (metres) following the first three joints.
    #[must_use]
    pub fn with_end_effector(mut self) -> Self {
        self.ee = Some(self.state.iter().map(|r| [r[0], r[1], r[2]]).collect());
        self
    }

    /// Adds `delta` metres to the end-effector x at `rows`.
    #[must_use]
    pub fn ee_glitch(mut self, rows: std::ops::Range<usize>, delta: f64) -> Self {
        if let Some(ee) = &mut self.ee {
            for row in rows {
                if let Some(p) = ee.get_mut(row) {
                    p[0] += delta;
                }
            }
        }
        self
    }

    /// Adds the RLDS step streams of a successful demonstration on the table's timeline:
    /// `is_first` on row 0, `is_last` and `is_terminal` on the final row, `reward` 1 and
    /// `discount` 0 on the final row (0 and 1 elsewhere).
    #[must_use]
    pub fn rlds_steps(self) -> Self {
        let last = self.rows.saturating_sub(1);
        let at = |row: usize, on: f64, off: f64| -> Vec<f64> {
            (0..self.rows)
                .map(|i| if i == row { on } else { off })
                .collect()
        };
        let (first, last_flag, reward, discount) = (
            at(0, 1.0, 0.0),
            at(last, 1.0, 0.0),
            at(last, 1.0, 0.0),
            at(last, 0.0, 1.0),
        );
        self.table_series("is_first", first)
            .table_series("is_last", last_flag.clone())
            .table_series("is_terminal", last_flag)
            .table_series("reward", reward)
            .table_series("discount", discount)
    }

    /// Adds, or replaces, the one-column stream `name` on the table's timeline.
    #[must_use]
    pub fn table_series(mut self, name: &str, values: Vec<f64>) -> Self {
        self.series.retain(|(n, _)| n != name);
        self.series.push((name.to_owned(), values));
        self
    }

    /// Gives the table rows and the camera frames receipt times (ROS `log_time`): their current
    /// capture time plus `latency(i)` ns. Later changes to the capture times leave these alone,
    /// as a recorder's clock would.
    #[must_use]
    pub fn receipt_latency(mut self, latency: impl Fn(usize) -> i64) -> Self {
        self.table_receipt = Some(
            self.table_nanos
                .iter()
                .enumerate()
                .map(|(i, t)| t + latency(i))
                .collect(),
        );
        self.camera_receipt = self.cameras.first().map(|(_, nanos, _)| {
            nanos
                .iter()
                .enumerate()
                .map(|(i, t)| t + latency(i))
                .collect()
        });
        self
    }

    /// Stamps table rows `rows` with the capture time of the first of them (a frozen clock).
    #[must_use]
    pub fn freeze_table_time(mut self, rows: std::ops::Range<usize>) -> Self {
        if let Some(&frozen) = self.table_nanos.get(rows.start) {
            for row in rows {
                if let Some(t) = self.table_nanos.get_mut(row) {
                    *t = frozen;
                }
            }
        }
        self
    }

    /// References the camera's frames as encoded images in a record, with `digest(i)` as the
    /// CRC-32C of frame `i` (equal digests: repeated, placeholder frames).
    #[must_use]
    pub fn camera_frame_digests(mut self, digest: impl Fn(usize) -> u32) -> Self {
        let count = self.cameras.first().map_or(0, |(_, nanos, _)| nanos.len());
        self.camera_digests = Some((0..count).map(digest).collect());
        self
    }

    /// Builds the episode.
    ///
    /// # Panics
    ///
    /// When a builder method left rows of unequal length (a bug in the testkit).
    pub fn build(self) -> Episode {
        let names = self.names.clone();
        let table = |name: &str, kinds: Vec<ColumnKind>, rows: &[Vec<f64>]| Stream {
            name: name.to_owned(),
            timestamps: Timestamps::measured(self.table_nanos.clone(), self.table_provenance),
            frame_index: Some(self.frame_index.clone()),
            unit: Some("rad".to_owned()),
            data: StreamData::Numeric(
                NumericData::new(7, rows.iter().flatten().copied().collect(), names.clone())
                    .unwrap_or_else(|error| panic!("testkit built ragged rows: {error}"))
                    .with_kinds(kinds),
            ),
        };
        // Six joints and a gripper, measured (state) and commanded as absolute targets (action).
        let state_kinds = [
            vec![ColumnKind::JointPosition; 6],
            vec![ColumnKind::GripperPosition],
        ]
        .concat();
        let action_kinds = [
            vec![ColumnKind::AbsoluteAction; 6],
            vec![ColumnKind::GripperCommand],
        ]
        .concat();
        let mut streams = vec![
            table("observation.state", state_kinds, &self.state),
            table("action", action_kinds, &self.action),
        ];
        for (name, values) in &self.series {
            let mut stream = table(name, Vec::new(), &[]);
            stream.unit = None;
            stream.data = StreamData::Numeric(
                NumericData::new(1, values.clone(), vec![name.clone()])
                    .unwrap_or_else(|error| panic!("testkit built ragged rows: {error}")),
            );
            streams.push(stream);
        }
        if let Some(receipt) = &self.table_receipt {
            for stream in &mut streams {
                stream.timestamps.receipt = Some(receipt.clone());
            }
        }
        let mut roles = StreamRoles {
            action: Some(ChannelRef::whole("action")),
            grippers: vec![ChannelRef::columns("observation.state", vec![6])],
            ee_position: None,
            joint_positions: Some(ChannelRef::whole("observation.state")),
        };
        if let Some(ee) = &self.ee {
            let mut stream = table("observation.eef_pos", Vec::new(), &[]);
            stream.unit = Some("m".to_owned());
            stream.data = StreamData::Numeric(
                NumericData::new(
                    3,
                    ee.iter().flatten().copied().collect(),
                    vec!["x".into(), "y".into(), "z".into()],
                )
                .unwrap_or_else(|error| panic!("testkit built ragged rows: {error}"))
                .with_kind(ColumnKind::EePosition),
            );
            streams.push(stream);
            roles.ee_position = Some(ChannelRef::whole("observation.eef_pos"));
        }
        for (name, nanos, provenance) in &self.cameras {
            let mut timestamps = Timestamps::measured(nanos.clone(), *provenance);
            timestamps.receipt.clone_from(&self.camera_receipt);
            let source = match &self.camera_digests {
                Some(digests) => FrameSource::Record {
                    path: "data/episodes.tfrecord-00000-of-00001".into(),
                    offset: 0,
                    len: 0,
                    feature: format!("steps/{name}"),
                    frame_sizes: vec![4096; digests.len()],
                    frame_crc32c: digests.clone(),
                },
                None => FrameSource::Video {
                    path: "videos/wrist.mp4".into(),
                    from_secs: 0.0,
                    to_secs: None,
                },
            };
            streams.push(Stream {
                name: name.clone(),
                timestamps,
                frame_index: None,
                unit: None,
                data: StreamData::Frames(FrameData {
                    source,
                    count: nanos.len(),
                    size: Some((96, 72)),
                    encoding: Some("h264".to_owned()),
                }),
            });
        }
        Episode {
            meta: self.meta,
            streams,
            roles,
            declared: self.declared,
            read_issues: Vec::new(),
        }
    }
}
