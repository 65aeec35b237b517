//! Turns one episode of an HDF5 file (a `data/demo_N` group, or a whole file) into an
//! [`Episode`].

use std::path::{Path, PathBuf};

use hdf5::{File, Group};
use roboqc_model::{
    ChannelRef, ColumnKind, Episode, EpisodeReadError, FrameData, FrameSource, NumericData,
    ReadIssue, ReadIssueKind, ReadOptions, Stream, StreamData, TimeProvenance, Timestamps,
};
use serde_json::Value;

use crate::h5::{self, MAX_ATTR_TEXT, NumericFail};
use crate::layout::{self, ActionConvention, Layout};

/// robosuite's default `control_freq` (`robosuite/environments/base.py`), used when a file
/// does not record the one it was collected at.
pub const ROBOSUITE_DEFAULT_HZ: f64 = 20.0;
/// ACT's `DT = 0.02` s (`constants.py`): ALOHA episodes are recorded at 50 Hz.
pub const ALOHA_HZ: f64 = 50.0;
/// The rate assumed for a generic file with neither timestamps nor a configured fps.
pub const GENERIC_DEFAULT_HZ: f64 = 30.0;

/// Where one episode lives, found by [`crate::Hdf5Dataset::open`] without reading bulk data.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Plan {
    /// The file.
    pub file: PathBuf,
    /// The layout, or why the file could not be opened at all.
    pub layout: Result<Layout, String>,
    /// `data/demo_N` for multi-demo layouts; `None` when the episode is the whole file.
    pub demo: Option<String>,
    /// The entry id this plan answers to.
    pub id: String,
    /// The robomimic filter keys (`mask/<key>`) that list this demo, read once per file when
    /// it is listed: each list names every demo of its split, so reading them per demo would
    /// cost the square of the number of demos.
    pub masks: Vec<String>,
    /// `num_samples`, else the first dimension of the main dataset, found when listed.
    pub declared_length: Option<u64>,
}

/// Dataset-wide context.
pub struct Context<'a> {
    /// Dataset name for the metadata.
    pub dataset: &'a str,
    /// The user's options.
    pub options: &'a ReadOptions,
}

/// What a dataset becomes, when its layout says so (otherwise its name decides).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Content {
    /// Camera frames, referenced.
    Camera,
    /// Numbers, every column of one kind.
    All(ColumnKind),
    /// The actions, read by the file's [`ActionConvention`].
    Action,
    /// ALOHA's per-arm vectors: the arm joints of `kind`, the gripper columns (6 and 13)
    /// gripper positions (`qpos`) or gripper commands (`action`).
    ArmsThenGripper(ColumnKind),
}

/// Reads the episode a plan points at.
pub fn read(plan: &Plan, index: u64, ctx: &Context<'_>) -> Result<Episode, EpisodeReadError> {
    read_with(plan, index, ctx, &mut |path| File::open(path))
}

/// [`read`], opening the file with `open` (a worker keeps its last file open between demos).
pub fn read_with(
    plan: &Plan,
    index: u64,
    ctx: &Context<'_>,
    open: &mut dyn FnMut(&Path) -> hdf5::Result<File>,
) -> Result<Episode, EpisodeReadError> {
    let fail = |message: String, hint: &str| EpisodeReadError {
        path: plan.file.clone(),
        stream: None,
        message,
        hint: hint.to_owned(),
    };
    let layout = plan.layout.clone().map_err(|message| {
        fail(
            message,
            "the file is not readable HDF5 (corrupt, truncated or another format); re-copy or \
             re-export it",
        )
    })?;
    let file = open(&plan.file).map_err(|error| {
        fail(
            format!("cannot open the HDF5 file: {error}"),
            "check that the file exists, is readable and is complete",
        )
    })?;
    let group: Group = match &plan.demo {
        Some(demo) => file.group(demo).map_err(|error| {
            fail(
                format!("cannot open group `{demo}`: {error}"),
                "the file changed since it was listed, or the group is damaged",
            )
        })?,
        None => file.group("/").map_err(|error| {
            fail(
                format!("cannot open the root group: {error}"),
                "the file is damaged",
            )
        })?,
    };
    let mut reader = EpisodeReader {
        file: &file,
        group: &group,
        path: &plan.file,
        layout,
        options: ctx.options,
        episode: Episode::default(),
        fps: None,
        recorded: None,
        consumed: Vec::new(),
        action: None,
        masks: &plan.masks,
        opened: std::collections::BTreeMap::new(),
    };
    ctx.dataset.clone_into(&mut reader.episode.meta.dataset);
    reader.episode.meta.episode_index = index;
    reader.episode.meta.episode_id = Some(plan.id.clone());
    reader.episode.meta.source_files = vec![plan.file.clone()];
    reader.run(plan.demo.as_deref());
    Ok(reader.episode)
}

struct EpisodeReader<'a> {
    file: &'a File,
    group: &'a Group,
    path: &'a Path,
    layout: Layout,
    options: &'a ReadOptions,
    episode: Episode,
    /// The rate nominal timestamps are built from.
    fps: Option<f64>,
    /// Measured timestamps, in nanoseconds, when the file or the options provide them.
    recorded: Option<Timestamps>,
    /// Dataset paths (relative to the episode group) already used, so they are not added twice.
    consumed: Vec<String>,
    /// The action convention the file states (its controller), when it states one.
    action: Option<ActionConvention>,
    /// The filter keys listing this demo.
    masks: &'a [String],
    /// Datasets opened while listing the episode group, by path.
    opened: std::collections::BTreeMap<String, hdf5::Dataset>,
}

impl EpisodeReader<'_> {
    fn run(&mut self, demo: Option<&str>) {
        if let Some(demo) = demo {
            self.read_demo_metadata(demo);
        } else {
            for (key, value) in h5::scalar_attrs(self.group) {
                self.apply_attr(&key, &value);
            }
        }
        self.decide_fps();
        self.read_timestamps();
        self.read_configured_streams();
        match self.layout {
            Layout::Robomimic | Layout::Robosuite => self.read_demo_streams(),
            Layout::Aloha => self.read_aloha_streams(),
            Layout::Generic => self.read_generic_streams(),
        }
        self.assign_roles();
        self.check_empty();
    }

    /// The datasets of the episode group (paths relative to it, `skip`: first-level groups
    /// left out), opened once and kept for [`EpisodeReader::dataset`].
    fn list_datasets(&mut self, skip: &[&str]) -> Vec<String> {
        let found = h5::datasets_opened(self.group, skip);
        let paths = found.iter().map(|(path, _)| path.clone()).collect();
        for (path, dataset) in found {
            self.opened.entry(path).or_insert(dataset);
        }
        paths
    }

    /// The dataset at `path`, from those already opened when it is one of them.
    fn dataset(&self, path: &str) -> Option<hdf5::Dataset> {
        match self.opened.get(path) {
            Some(dataset) => Some(dataset.clone()),
            None => h5::dataset(self.group, path),
        }
    }

    fn issue(&mut self, kind: ReadIssueKind, stream: Option<&str>, message: String, hint: &str) {
        self.episode.read_issues.push(ReadIssue {
            kind,
            stream: stream.map(str::to_owned),
            path: Some(self.path.to_path_buf()),
            message,
            hint: hint.to_owned(),
        });
    }

    fn extra(&mut self, key: &str, value: impl Into<String>) {
        self.episode.meta.extra.insert(key.to_owned(), value.into());
    }

    /// Files one attribute through the shared spellings, unless it is too long to be metadata.
    fn apply_attr(&mut self, key: &str, value: &str) {
        if value.len() > MAX_ATTR_TEXT {
            let omitted = self.episode.meta.extra.entry("omitted_attrs".to_owned());
            let list = omitted.or_default();
            if !list.is_empty() {
                list.push(',');
            }
            list.push_str(key);
            return;
        }
        self.episode.meta.apply_key(key, value);
    }

    // ---- metadata -------------------------------------------------------------------------

    fn read_demo_metadata(&mut self, demo: &str) {
        let data_attrs = self
            .file
            .group("data")
            .map(|data| h5::scalar_attrs(&data))
            .unwrap_or_default();
        for (key, value) in data_attrs {
            match key.as_str() {
                "env_args" | "env_info" => self.apply_env_json(&key, &value),
                // Checked later against the sum of `num_samples`, across episodes.
                "total" => self.extra("declared_total", value),
                "env" => {
                    self.extra("env", value.clone());
                    self.episode.meta.task.get_or_insert(value);
                }
                _ => self.apply_attr(&key, &value),
            }
        }
        for (key, value) in h5::scalar_attrs(self.group) {
            match key.as_str() {
                "num_samples" => {
                    if let Ok(length) = value.parse::<u64>() {
                        self.episode.declared.length =
                            Some((length, format!("{demo} attrs num_samples")));
                    }
                }
                "ep_meta" => self.apply_json_object(&key, &value),
                _ => self.apply_attr(&key, &value),
            }
        }
        if self.layout == Layout::Robomimic {
            self.apply_masks();
        }
    }

    /// `env_args` (robomimic, robosuite ≥ 1.3) or `env_info` (robosuite 1.0–1.4 raw demos).
    fn apply_env_json(&mut self, key: &str, text: &str) {
        let Ok(Value::Object(json)) = serde_json::from_str::<Value>(text) else {
            self.extra(key, "not a JSON object");
            return;
        };
        let kwargs = json.get("env_kwargs").and_then(Value::as_object);
        if let Some(name) = json.get("env_name").and_then(Value::as_str) {
            self.extra("env", name);
            self.episode
                .meta
                .task
                .get_or_insert_with(|| name.to_owned());
        }
        let robots = json
            .get("robots")
            .or_else(|| kwargs.and_then(|kwargs| kwargs.get("robots")));
        let robots = match robots {
            Some(Value::String(robot)) => Some(robot.clone()),
            Some(Value::Array(list)) => Some(
                list.iter()
                    .filter_map(Value::as_str)
                    .collect::<Vec<_>>()
                    .join(","),
            ),
            _ => None,
        };
        let arms = robots.as_ref().map(|robots| robots.split(',').count());
        if let Some(robots) = robots.filter(|robots| !robots.is_empty()) {
            self.episode.meta.robot_type = Some(robots);
        }
        let controller = kwargs
            .and_then(|kwargs| kwargs.get("controller_configs"))
            .map(|configs| (configs, format!("{key} env_kwargs.controller_configs")))
            .or_else(|| {
                json.get("controller_configs")
                    .map(|configs| (configs, format!("{key} controller_configs")))
            });
        if let Some((configs, place)) = controller {
            self.action = layout::controller_convention(configs, arms, &place);
        }
        let control_freq = kwargs
            .and_then(|kwargs| kwargs.get("control_freq"))
            .map(|value| (value, format!("{key} env_kwargs.control_freq")))
            .or_else(|| {
                json.get("control_freq")
                    .map(|value| (value, format!("{key} control_freq")))
            });
        if let Some((hz, source)) =
            control_freq.and_then(|(value, source)| Some((value.as_f64()?, source)))
            && hz.is_finite()
            && hz > 0.0
        {
            self.fps = Some(hz);
            self.extra("fps_source", source);
        }
    }

    /// robocasa's `ep_meta` (and similar) JSON objects: every scalar member is metadata.
    fn apply_json_object(&mut self, key: &str, text: &str) {
        let Ok(Value::Object(json)) = serde_json::from_str::<Value>(text) else {
            self.apply_attr(key, text);
            return;
        };
        for (member, value) in json {
            let text = match value {
                Value::String(text) => text,
                Value::Bool(flag) => flag.to_string(),
                Value::Number(number) => number.to_string(),
                // Nested layouts and object lists are kept whole, as JSON, when short.
                Value::Array(_) | Value::Object(_) => value.to_string(),
                Value::Null => continue,
            };
            self.apply_attr(&member, &text);
        }
    }

    /// robomimic filter keys: `mask/<key>` lists the demos in each split or subset (read
    /// once per file, into [`Plan::masks`]).
    fn apply_masks(&mut self) {
        let mut other = Vec::new();
        for key in self.masks {
            match key.as_str() {
                "train" | "valid" | "test" => self.episode.meta.split = Some(key.clone()),
                _ => other.push(key.as_str()),
            }
        }
        if !other.is_empty() {
            self.extra("filter_keys", other.join(","));
        }
    }

    // ---- time -----------------------------------------------------------------------------

    fn decide_fps(&mut self) {
        if let Some(fps) = self.options.fps {
            self.fps = Some(fps);
            self.extra("fps_source", "configured (ReadOptions.fps)");
            return;
        }
        match self.layout {
            Layout::Robomimic | Layout::Robosuite if self.fps.is_none() => {
                // robosuite files written before `control_freq` was recorded (all the 1.0–1.4
                // raw demos) were collected at the environment default.
                self.fps = Some(ROBOSUITE_DEFAULT_HZ);
                self.extra("fps_assumed", ROBOSUITE_DEFAULT_HZ.to_string());
                self.extra(
                    "fps_source",
                    "robosuite default control_freq (the file records none)",
                );
            }
            Layout::Aloha => {
                self.fps = Some(ALOHA_HZ);
                self.extra("fps_assumed", ALOHA_HZ.to_string());
                self.extra("fps_source", "ALOHA/ACT convention (DT = 0.02 s)");
            }
            _ => {}
        }
    }

    /// Measured timestamps: the configured dataset, or (generic files only) a dataset called
    /// `timestamp`, `timestamps` or `time`.
    fn read_timestamps(&mut self) {
        let (path, factor) = if let Some((path, factor)) = &self.options.timestamps {
            self.extra(
                "timestamp_unit",
                format!("configured: x{factor} to seconds"),
            );
            (path.clone(), Some(*factor))
        } else if self.layout == Layout::Generic {
            let found = self.list_datasets(&[]).into_iter().find(|path| {
                let name = path.rsplit('/').next().unwrap_or(path);
                matches!(name, "timestamp" | "timestamps" | "time")
            });
            match found {
                Some(path) => (path, None),
                None => return,
            }
        } else {
            return;
        };
        let Some(dataset) = self.dataset(&path) else {
            self.issue(
                ReadIssueKind::MissingStream,
                Some(&path),
                format!("the timestamp dataset `{path}` is not in the episode"),
                "fix the timestamps path in roboqc.toml",
            );
            return;
        };
        self.consumed.push(path.clone());
        let values = match h5::read_f64(&dataset) {
            Ok(values) => values,
            Err(fail) => {
                self.numeric_issue(&path, fail);
                return;
            }
        };
        let factor = factor.unwrap_or_else(|| {
            let (unit, why) = layout::guess_time_unit(&values);
            self.extra("timestamp_unit", why);
            unit.to_secs()
        });
        self.extra("timestamps_dataset", path.clone());
        self.extra("timestamps_dtype", h5::dtype_name(&dataset));
        let secs: Vec<f64> = values.iter().map(|value| value * factor).collect();
        if self.options.fps.is_none()
            && let Some(step) = layout::median_positive_step(&secs)
        {
            self.fps = Some(1.0 / step);
            self.extra("fps_source", format!("median step of `{path}`"));
        }
        self.recorded = Some(Timestamps::from_secs(secs, TimeProvenance::Recorded));
    }

    /// Timestamps for a stream of `len` samples: the recorded ones when they match, else the
    /// nominal grid (a generic file with no rate at all gets 30 Hz, said in `fps_assumed`).
    fn timestamps_for(&mut self, len: usize) -> Timestamps {
        if let Some(recorded) = self.recorded.as_ref().filter(|ts| ts.len() == len) {
            return recorded.clone();
        }
        let fps = if let Some(fps) = self.fps {
            fps
        } else {
            self.fps = Some(GENERIC_DEFAULT_HZ);
            self.extra("fps_assumed", GENERIC_DEFAULT_HZ.to_string());
            self.extra("fps_source", "assumed: no timestamps and no configured fps");
            GENERIC_DEFAULT_HZ
        };
        Timestamps::nominal(len, fps)
    }

    // ---- streams --------------------------------------------------------------------------

    fn numeric_issue(&mut self, path: &str, fail: NumericFail) {
        match fail {
            NumericFail::WrongType(why) => self.issue(
                ReadIssueKind::WrongType,
                Some(path),
                format!("dataset `{path}` cannot be read as numbers: {why}"),
                "map only numeric datasets to streams, or ignore this one",
            ),
            NumericFail::Unreadable(why) => self.issue(
                ReadIssueKind::Corrupt,
                Some(path),
                format!("dataset `{path}` cannot be read: {why}"),
                "the file is damaged; re-copy or re-export it",
            ),
        }
    }

    /// Adds the dataset at `path` as a stream called `name`. Pixels are never read: a camera
    /// is a reference to the dataset with its count and size from the shape.
    fn add_stream(&mut self, name: &str, path: &str, content: Option<Content>) {
        let Some(dataset) = self.dataset(path) else {
            return;
        };
        self.consumed.push(path.to_owned());
        let shape = h5::shape(&dataset);
        let is_uint8 = h5::is_uint8(&dataset);
        let camera = match content {
            Some(content) => content == Content::Camera,
            None => layout::is_camera(path, is_uint8, shape.len()),
        };
        let Some(&len) = shape.first() else {
            self.extra(&format!("scalar_dataset.{path}"), h5::dtype_name(&dataset));
            return;
        };
        if camera {
            let frames = self.frames(path, &shape, &dataset);
            let timestamps = self.timestamps_for(len);
            self.episode.streams.push(Stream {
                name: name.to_owned(),
                timestamps,
                frame_index: None,
                unit: None,
                data: StreamData::Frames(frames),
            });
            return;
        }
        let values = match h5::read_f64(&dataset) {
            Ok(values) => values,
            Err(fail) => return self.numeric_issue(path, fail),
        };
        let dims: usize = shape.iter().skip(1).product();
        let names = column_names(self.layout, path, dims);
        let data = match NumericData::new(dims, values, names) {
            Ok(data) => data,
            Err(error) => {
                return self.issue(
                    ReadIssueKind::WrongType,
                    Some(path),
                    format!("dataset `{path}` of shape {shape:?} is not a table: {error}"),
                    "only [T, ...] datasets with at least one value per step are streams",
                );
            }
        };
        let kinds = self.column_kinds(content, name, path, dims);
        let unit = (kinds.iter().all(|&kind| kind == ColumnKind::EePosition)
            && path.contains("eef_pos"))
        .then(|| "m".to_owned());
        let data = data.with_kinds(kinds);
        let timestamps = self.timestamps_for(len);
        self.episode.streams.push(Stream {
            name: name.to_owned(),
            timestamps,
            frame_index: None,
            unit,
            data: StreamData::Numeric(data),
        });
    }

    /// What each of the `dims` columns of stream `name` (dataset `path`) measures.
    fn column_kinds(
        &mut self,
        content: Option<Content>,
        name: &str,
        path: &str,
        dims: usize,
    ) -> Vec<ColumnKind> {
        match content {
            Some(Content::All(kind)) => vec![kind; dims],
            Some(Content::ArmsThenGripper(kind)) => {
                layout::with_grippers(dims, kind, &layout::gripper_columns(dims))
            }
            Some(Content::Action) => {
                let convention = self.action_convention();
                self.extra("action_convention", convention.source.clone());
                convention.kinds(dims)
            }
            Some(Content::Camera) | None => {
                // A configured stream is named for its role (`action`); its dataset path may
                // say more when the name says nothing.
                let by_name = layout::kinds_by_name(name, dims);
                if name != path && by_name.iter().all(|&kind| kind == ColumnKind::Other) {
                    layout::kinds_by_name(path, dims)
                } else {
                    by_name
                }
            }
        }
    }

    /// The file's action convention, else the layout's: robosuite's OSC deltas for robomimic
    /// and robosuite files that name no controller.
    fn action_convention(&self) -> ActionConvention {
        self.action
            .clone()
            .unwrap_or_else(ActionConvention::robosuite_default)
    }

    fn frames(&self, path: &str, shape: &[usize], dataset: &hdf5::Dataset) -> FrameData {
        let count = shape.first().copied().unwrap_or(0);
        let to_u32 = |value: Option<&usize>| value.and_then(|&v| u32::try_from(v).ok());
        let compressed = shape.len() == 2 && h5::is_uint8(dataset);
        let (size, encoding) = if compressed {
            // ACT's compressed episodes pad each JPEG to the longest one; the size comes from
            // the first frame's header (one row read, nothing decoded).
            let first = if count > 0 {
                dataset
                    .read_slice_1d::<u8, _>((0_usize, ..))
                    .ok()
                    .map(|row| row.to_vec())
            } else {
                None
            };
            (
                first.as_deref().and_then(layout::jpeg_size),
                Some("jpeg".to_owned()),
            )
        } else {
            let size = to_u32(shape.get(2)).zip(to_u32(shape.get(1)));
            let channels = if shape.len() >= 4 {
                shape.last().copied()
            } else {
                Some(1)
            };
            let dtype = h5::dtype_name(dataset);
            let encoding = match (dtype.as_str(), channels) {
                ("uint8", Some(3)) => "rgb8".to_owned(),
                ("uint8", Some(4)) => "rgba8".to_owned(),
                ("uint8", Some(1)) => "mono8".to_owned(),
                ("uint16", Some(1)) => "mono16".to_owned(),
                (other, Some(c)) => format!("{other}x{c}"),
                (other, None) => other.to_owned(),
            };
            (size, Some(encoding))
        };
        FrameData {
            source: FrameSource::Hdf5 {
                path: self.path.to_path_buf(),
                dataset: full_path(self.group, path),
            },
            count,
            size,
            encoding,
        }
    }

    /// `ReadOptions.streams`: explicit stream name → dataset path, for any layout.
    fn read_configured_streams(&mut self) {
        let configured: Vec<(String, String)> = self
            .options
            .streams
            .iter()
            .map(|(name, path)| (name.clone(), path.clone()))
            .collect();
        for (name, path) in configured {
            if self.dataset(&path).is_none() {
                self.issue(
                    ReadIssueKind::MissingStream,
                    Some(&name),
                    format!("stream `{name}` is configured as dataset `{path}`, which is not in the episode"),
                    "fix the dataset path in roboqc.toml",
                );
                continue;
            }
            let content = layout::is_camera(&name, false, 2).then_some(Content::Camera);
            self.add_stream(&name, &path, content);
        }
    }

    fn is_consumed(&self, path: &str) -> bool {
        self.consumed.iter().any(|used| used == path)
    }

    fn read_demo_streams(&mut self) {
        // `next_obs/*` repeats `obs/*` shifted by one step (robomimic stores it for offline RL);
        // reading it would only duplicate every observation stream.
        let paths = self.list_datasets(&["next_obs"]);
        if self.layout == Layout::Robomimic && !paths.iter().any(|path| path == "actions") {
            self.issue(
                ReadIssueKind::MissingStream,
                Some("actions"),
                "the demo has no `actions` dataset".to_owned(),
                "re-export the demo with its actions; robomimic cannot train on it",
            );
        }
        let length = self.episode_length(&paths, "actions");
        let mut unaligned = Vec::new();
        for path in paths {
            if self.is_consumed(&path) {
                continue;
            }
            let conventional = path.starts_with("obs/")
                || matches!(path.as_str(), "actions" | "rewards" | "dones" | "states");
            // Conventional datasets are kept whatever their length, so that a length check can
            // see a mismatch; side tables at another rate (robosuite's `user_info/*` at the
            // teleop device rate) would get a false time axis, so they are only listed.
            if !conventional && self.first_dim(&path) != length {
                unaligned.push(path);
                continue;
            }
            let content = match path.as_str() {
                "actions" => Some(Content::Action),
                "rewards" | "dones" | "states" => Some(Content::All(ColumnKind::Other)),
                _ => None,
            };
            self.add_stream(&path.clone(), &path, content);
        }
        if !unaligned.is_empty() {
            self.extra("unaligned_datasets", unaligned.join(","));
        }
    }

    fn read_aloha_streams(&mut self) {
        let paths = self.list_datasets(&[]);
        let length = self.episode_length(&paths, "action");
        let mut unaligned = Vec::new();
        for path in paths {
            // `compress_len` is [cameras, T]: bookkeeping for the JPEG rows, not a stream.
            if self.is_consumed(&path) || path == "compress_len" {
                continue;
            }
            // ACT's `record_episodes.py`: `qpos` and `action` are six arm joints then the
            // gripper per arm (the action is the leader arms' absolute joint positions);
            // `qvel` is every joint's velocity, the grippers' too; `effort` their efforts.
            let content = match path.as_str() {
                "action" => Some(Content::ArmsThenGripper(ColumnKind::AbsoluteAction)),
                "observations/qpos" => Some(Content::ArmsThenGripper(ColumnKind::JointPosition)),
                "observations/qvel" => Some(Content::All(ColumnKind::JointVelocity)),
                "observations/effort" => Some(Content::All(ColumnKind::JointEffort)),
                _ if path.starts_with("observations/images/") => Some(Content::Camera),
                _ => None,
            };
            if content.is_none() && self.first_dim(&path) != length {
                unaligned.push(path);
                continue;
            }
            self.add_stream(&path.clone(), &path, content);
        }
        if !unaligned.is_empty() {
            self.extra("unaligned_datasets", unaligned.join(","));
        }
    }

    fn read_generic_streams(&mut self) {
        let paths: Vec<String> = self
            .list_datasets(&[])
            .into_iter()
            .filter(|path| !self.is_consumed(path))
            .collect();
        let lengths: Vec<usize> = paths.iter().filter_map(|p| self.first_dim(p)).collect();
        let length = self
            .recorded
            .as_ref()
            .map(Timestamps::len)
            .or_else(|| layout::most_common_length(&lengths));
        let mut unaligned = Vec::new();
        for path in paths {
            if self.first_dim(&path) == length {
                self.add_stream(&path.clone(), &path, None);
            } else {
                unaligned.push(path);
            }
        }
        if !unaligned.is_empty() {
            self.extra("unaligned_datasets", unaligned.join(","));
        }
    }

    fn first_dim(&self, path: &str) -> Option<usize> {
        self.dataset(path)
            .and_then(|ds| h5::shape(&ds).first().copied())
    }

    /// Steps in the episode: the main dataset's first dimension, else the declared count, else
    /// the most common first dimension.
    fn episode_length(&self, paths: &[String], main: &str) -> Option<usize> {
        if let Some(length) = self.first_dim(main) {
            return Some(length);
        }
        if let Some((length, _)) = &self.episode.declared.length {
            return usize::try_from(*length).ok();
        }
        let lengths: Vec<usize> = paths.iter().filter_map(|p| self.first_dim(p)).collect();
        layout::most_common_length(&lengths)
    }

    // ---- roles ----------------------------------------------------------------------------

    fn dims_of(&self, name: &str) -> Option<usize> {
        match &self.episode.stream(name)?.data {
            StreamData::Numeric(numeric) => Some(numeric.dims()),
            StreamData::Frames(_) => None,
        }
    }

    fn assign_roles(&mut self) {
        let mut roles = std::mem::take(&mut self.episode.roles);
        match self.layout {
            Layout::Robosuite => {
                if let Some(dims) = self.dims_of("actions") {
                    let columns = self.action_convention().gripper_columns(dims);
                    if !columns.is_empty() {
                        roles.grippers = columns
                            .into_iter()
                            .map(|column| ChannelRef::columns("actions", vec![column]))
                            .collect();
                    }
                }
            }
            Layout::Aloha => {
                if let Some(dims) = self.dims_of("observations/qpos") {
                    roles.grippers = layout::gripper_columns(dims)
                        .into_iter()
                        .map(|column| ChannelRef::columns("observations/qpos", vec![column]))
                        .collect();
                    roles.joint_positions = Some(ChannelRef::whole("observations/qpos"));
                }
            }
            Layout::Robomimic | Layout::Generic => {}
        }
        for stream in &self.episode.streams {
            let StreamData::Numeric(numeric) = &stream.data else {
                continue;
            };
            let kinds = numeric.kinds();
            let all = |wanted: fn(ColumnKind) -> bool| kinds.iter().all(|&kind| wanted(kind));
            let name = stream.name.rsplit('/').next().unwrap_or(&stream.name);
            let is_action = matches!(name, "action" | "actions")
                || (all(ColumnKind::is_action)
                    && kinds.iter().any(|kind| {
                        matches!(kind, ColumnKind::AbsoluteAction | ColumnKind::DeltaAction)
                    }));
            if is_action {
                if roles.action.is_none() {
                    roles.action = Some(ChannelRef::whole(&stream.name));
                }
            } else if all(ColumnKind::is_gripper) {
                // robosuite and ALOHA grippers are action / qpos columns, set above.
                if self.layout != Layout::Robosuite && self.layout != Layout::Aloha {
                    roles.grippers.push(ChannelRef::whole(&stream.name));
                }
            } else if all(|kind| kind == ColumnKind::EePosition) {
                if roles.ee_position.is_none()
                    && numeric.dims() == 3
                    && stream.unit.as_deref() == Some("m")
                {
                    roles.ee_position = Some(ChannelRef::whole(&stream.name));
                }
            } else if all(|kind| kind == ColumnKind::JointPosition)
                && roles.joint_positions.is_none()
            {
                roles.joint_positions = Some(ChannelRef::whole(&stream.name));
            }
        }
        self.episode.roles = roles;
        self.episode.meta.fps = self.fps;
    }

    fn check_empty(&mut self) {
        let steps = self
            .episode
            .roles
            .action
            .as_ref()
            .and_then(|action| self.episode.stream(&action.stream))
            .map(Stream::len)
            .or_else(|| self.episode.streams.iter().map(Stream::len).max());
        match steps {
            Some(0) => self.issue(
                ReadIssueKind::Empty,
                None,
                "the episode holds 0 steps".to_owned(),
                "drop the episode from the dataset, or re-record it",
            ),
            None => self.issue(
                ReadIssueKind::Empty,
                None,
                "the episode holds no time-series datasets".to_owned(),
                "check the layout, or map its datasets with `streams` in roboqc.toml",
            ),
            Some(_) => {}
        }
    }
}

/// The dataset's absolute path inside the file.
fn full_path(group: &Group, relative: &str) -> String {
    let base = group.name();
    let base = base.trim_end_matches('/');
    format!("{base}/{relative}")
}

/// Column names where the layout knows them; otherwise `0`, `1`, … (from [`NumericData`]).
fn column_names(layout: Layout, path: &str, dims: usize) -> Vec<String> {
    let name = path.rsplit('/').next().unwrap_or(path);
    if layout == Layout::Aloha && matches!(name, "qpos" | "qvel" | "effort" | "action") {
        return layout::aloha_joint_names(dims);
    }
    if name.contains("eef_pos") && dims == 3 {
        return ["x", "y", "z"].map(str::to_owned).to_vec();
    }
    Vec::new()
}

/// For each demo of a robomimic file, the filter keys (`mask/<key>`) that list it.
pub fn mask_index(file: &File) -> std::collections::BTreeMap<String, Vec<String>> {
    let mut index: std::collections::BTreeMap<String, Vec<String>> =
        std::collections::BTreeMap::new();
    let Ok(mask) = file.group("mask") else {
        return index;
    };
    for key in h5::members(&mask).0 {
        let Some(demos) = h5::dataset(&mask, &key).and_then(|ds| h5::read_strings(&ds)) else {
            continue;
        };
        for demo in demos {
            let keys = index.entry(demo).or_default();
            if !keys.contains(&key) {
                keys.push(key.clone());
            }
        }
    }
    index
}
