//! `meta/info.json`: version, fps, path templates and the feature table.

use std::fmt::Write as _;

use roboqc_model::ColumnKind;
use serde_json::Value;

use crate::column_kinds::column_kinds;

/// The layout generations this crate reads. v2.0 and v2.1 differ only in where per-episode
/// stats live (v2.1 adds `meta/episodes_stats.jsonl`), so they share one reader.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Layout {
    /// One parquet and one mp4 per episode; meta in JSON lines.
    V2,
    /// Many episodes per parquet and mp4; meta in parquet.
    V3,
}

/// What `meta/info.json` says, in the shape the reader needs.
#[derive(Debug, Clone)]
pub(crate) struct Info {
    pub version: String,
    pub layout: Layout,
    pub fps: Option<f64>,
    pub robot_type: Option<String>,
    pub chunks_size: u64,
    pub data_path: String,
    pub video_path: Option<String>,
    /// `(split name, first episode, end episode)` from ranges like `"train": "0:100"`.
    pub splits: Vec<(String, u64, u64)>,
    pub features: Vec<Feature>,
}

/// One entry of `features`.
#[derive(Debug, Clone)]
pub(crate) struct Feature {
    pub name: String,
    pub dtype: String,
    pub shape: Vec<usize>,
    /// One name per dimension, flattened from whichever form the writer used.
    pub names: Vec<String>,
    /// What each of its `shape.product()` columns measures ([`column_kinds`]), worked out once
    /// here rather than for every episode.
    pub kinds: Vec<ColumnKind>,
    pub video: VideoInfo,
}

/// The `info` block of a video feature (`video.width`, `video.codec`, `video.fps`).
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct VideoInfo {
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub codec: Option<String>,
    pub fps: Option<f64>,
}

/// How a feature is stored, which decides what stream it becomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FeatureClass {
    /// `float*`, `int*`, `uint*`, `bool`: a numeric stream.
    Numeric,
    /// Frames in an mp4 next to the table.
    Video,
    /// PNG bytes inside the table.
    Image,
    /// Strings and anything else: not a stream.
    Other,
}

/// Columns every LeRobot table has for bookkeeping; they are not streams.
pub(crate) const BOOKKEEPING: [&str; 5] = [
    "timestamp",
    "frame_index",
    "episode_index",
    "index",
    "task_index",
];

/// The most columns a declared feature shape is taken at its word for.
pub(crate) const MAX_DECLARED_DIMS: usize = 1 << 16;

impl Feature {
    /// The product of the declared shape (at least 1), saturating instead of overflowing.
    pub fn declared_dims(&self) -> usize {
        self.shape
            .iter()
            .fold(1_usize, |product, &dim| product.saturating_mul(dim))
            .max(1)
    }

    pub fn class(&self) -> FeatureClass {
        let dtype = self.dtype.as_str();
        if dtype == "video" {
            FeatureClass::Video
        } else if dtype == "image" {
            FeatureClass::Image
        } else if dtype == "bool"
            || dtype.starts_with("float")
            || dtype.starts_with("int")
            || dtype.starts_with("uint")
        {
            FeatureClass::Numeric
        } else {
            FeatureClass::Other
        }
    }

    pub fn is_bookkeeping(&self) -> bool {
        BOOKKEEPING.contains(&self.name.as_str())
    }
}

impl Info {
    /// The features whose declared per-episode min/max are compared with the data: the numeric
    /// ones that are not bookkeeping.
    pub fn ranged_features(&self) -> Vec<&str> {
        self.features
            .iter()
            .filter(|f| !f.is_bookkeeping() && f.class() == FeatureClass::Numeric)
            .map(|f| f.name.as_str())
            .collect()
    }
}

/// Why `info.json` could not be used.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum InfoProblem {
    /// `codebase_version` names a layout this crate does not read.
    Unsupported(String),
    /// A required key is missing or has the wrong type.
    Invalid(String),
}

/// Parses the JSON of `meta/info.json`.
pub(crate) fn parse_info(json: &Value) -> Result<Info, InfoProblem> {
    let version = json
        .get("codebase_version")
        .and_then(Value::as_str)
        .ok_or_else(|| InfoProblem::Unsupported("(no codebase_version)".to_owned()))?
        .to_owned();
    let layout = if version == "v2.0" || version == "v2.1" {
        Layout::V2
    } else if version.starts_with("v3.") {
        Layout::V3
    } else {
        return Err(InfoProblem::Unsupported(version));
    };
    let data_path = json
        .get("data_path")
        .and_then(Value::as_str)
        .ok_or_else(|| InfoProblem::Invalid("`data_path` is missing or not a string".to_owned()))?
        .to_owned();
    let features = match json.get("features") {
        Some(Value::Object(map)) => map
            .iter()
            .map(|(name, value)| parse_feature(name, value))
            .collect(),
        _ => {
            return Err(InfoProblem::Invalid(
                "`features` is missing or not an object".to_owned(),
            ));
        }
    };
    let splits = match json.get("splits") {
        Some(Value::Object(map)) => map
            .iter()
            .filter_map(|(name, range)| {
                let (start, end) = parse_split_range(range.as_str()?)?;
                Some((name.clone(), start, end))
            })
            .collect(),
        _ => Vec::new(),
    };
    Ok(Info {
        version,
        layout,
        fps: json.get("fps").and_then(Value::as_f64),
        robot_type: json
            .get("robot_type")
            .and_then(Value::as_str)
            .map(str::to_owned),
        // LeRobot's default; only v2 paths use it.
        chunks_size: json
            .get("chunks_size")
            .and_then(Value::as_u64)
            .filter(|&size| size > 0)
            .unwrap_or(1000),
        data_path,
        video_path: json
            .get("video_path")
            .and_then(Value::as_str)
            .map(str::to_owned),
        splits,
        features,
    })
}

fn parse_feature(name: &str, value: &Value) -> Feature {
    let info = value.get("info");
    let info_u32 = |key: &str| {
        info.and_then(|info| info.get(key))
            .and_then(Value::as_u64)
            .and_then(|v| u32::try_from(v).ok())
    };
    let mut feature = Feature {
        name: name.to_owned(),
        dtype: value
            .get("dtype")
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_owned(),
        shape: value
            .get("shape")
            .and_then(Value::as_array)
            .map(|dims| {
                dims.iter()
                    .filter_map(|dim| dim.as_u64().map(|d| d as usize))
                    .collect()
            })
            .unwrap_or_default(),
        names: value.get("names").map(flatten_names).unwrap_or_default(),
        video: VideoInfo {
            width: info_u32("video.width"),
            height: info_u32("video.height"),
            codec: info
                .and_then(|info| info.get("video.codec"))
                .and_then(Value::as_str)
                .map(str::to_owned),
            fps: info
                .and_then(|info| info.get("video.fps"))
                .and_then(Value::as_f64),
        },
        kinds: Vec::new(),
    };
    if feature.class() == FeatureClass::Numeric {
        // A declared shape is a claim: its kinds are worked out for at most MAX_DECLARED_DIMS
        // columns (a hostile `[4294967296]` would otherwise allocate 4 GiB here); the data
        // read later says how many columns there are.
        let dims = feature.declared_dims().min(MAX_DECLARED_DIMS);
        feature.kinds = column_kinds(&feature.name, &feature.names, dims);
    }
    feature
}

/// Dimension names come in three forms in the wild: a flat list (`["x", "y"]`), a list holding
/// one list (`[["x", "y"]]`, older Unitree and ALOHA exports) and a dict of one list
/// (`{"motors": ["x", "y"]}`, LeRobot's own v2 conversions). All become one flat list.
pub(crate) fn flatten_names(value: &Value) -> Vec<String> {
    let mut out = Vec::new();
    collect_names(value, &mut out);
    out
}

fn collect_names(value: &Value, out: &mut Vec<String>) {
    match value {
        Value::String(name) => out.push(name.clone()),
        Value::Array(items) => items.iter().for_each(|item| collect_names(item, out)),
        Value::Object(map) => map.values().for_each(|item| collect_names(item, out)),
        _ => {}
    }
}

/// `"0:100"` → `(0, 100)`, the half-open range of episode indices in a split.
pub(crate) fn parse_split_range(text: &str) -> Option<(u64, u64)> {
    let (start, end) = text.split_once(':')?;
    Some((start.trim().parse().ok()?, end.trim().parse().ok()?))
}

/// A value for one `{placeholder}` of a path template.
#[derive(Debug, Clone, Copy)]
pub(crate) enum TemplateValue<'a> {
    Int(u64),
    Text(&'a str),
}

/// Fills a Python-format path template such as
/// `data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet`. Only the forms LeRobot
/// writes are understood: `{name}` and `{name:0Nd}`; anything else is an error naming it.
pub(crate) fn fill_template(
    template: &str,
    values: &[(&str, TemplateValue<'_>)],
) -> Result<String, String> {
    let mut out = String::with_capacity(template.len() + 16);
    let mut rest = template;
    while let Some(open) = rest.find('{') {
        out.push_str(&rest[..open]);
        let after = &rest[open + 1..];
        let close = after
            .find('}')
            .ok_or_else(|| format!("unclosed `{{` in path template `{template}`"))?;
        let placeholder = &after[..close];
        let (name, spec) = placeholder.split_once(':').unwrap_or((placeholder, ""));
        let value = values
            .iter()
            .find(|(key, _)| *key == name)
            .map(|(_, value)| *value)
            .ok_or_else(|| {
                format!("unknown placeholder `{{{name}}}` in path template `{template}`")
            })?;
        match value {
            TemplateValue::Text(text) => out.push_str(text),
            TemplateValue::Int(number) => {
                let width = parse_int_spec(spec).ok_or_else(|| {
                    format!("unsupported format `{placeholder}` in path template `{template}`")
                })?;
                write!(out, "{number:0width$}").map_err(|error| error.to_string())?;
            }
        }
        rest = &after[close + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

/// `""` → 0, `"03d"` → 3, `"d"` → 0. A width over [`MAX_TEMPLATE_WIDTH`] is refused: `{n:0999999999d}`
/// would ask the formatter for a gigabyte of zeros (and panics it beyond `u16`).
fn parse_int_spec(spec: &str) -> Option<usize> {
    if spec.is_empty() {
        return Some(0);
    }
    let digits = spec.strip_suffix('d')?;
    if digits.is_empty() {
        return Some(0);
    }
    if !digits.bytes().all(|byte| byte.is_ascii_digit()) {
        return None;
    }
    let digits = digits.trim_start_matches('0');
    if digits.is_empty() {
        return Some(0);
    }
    digits
        .parse::<usize>()
        .ok()
        .filter(|&width| width <= MAX_TEMPLATE_WIDTH)
}

/// The widest zero-padded number a path template may ask for (LeRobot writes 3 and 6).
const MAX_TEMPLATE_WIDTH: usize = 32;

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn names_in_every_form_flatten() {
        assert_eq!(flatten_names(&json!(["a", "b"])), ["a", "b"]);
        assert_eq!(flatten_names(&json!([["a", "b", "c"]])), ["a", "b", "c"]);
        assert_eq!(
            flatten_names(&json!({"motors": ["m0", "m1"]})),
            ["m0", "m1"]
        );
        assert!(flatten_names(&json!(null)).is_empty());
    }

    #[test]
    fn numeric_features_get_their_column_kinds_once() {
        let state = parse_feature(
            "observation.state",
            &json!({"dtype": "float32", "shape": [3], "names": {"motors": ["a.pos", "b.pos", "gripper.pos"]}}),
        );
        assert_eq!(
            state.kinds,
            [
                ColumnKind::JointPosition,
                ColumnKind::JointPosition,
                ColumnKind::GripperPosition
            ]
        );
        let unnamed = parse_feature("action", &json!({"dtype": "float32", "shape": [2]}));
        assert_eq!(unnamed.kinds, [ColumnKind::AbsoluteAction; 2]);
        let camera = parse_feature(
            "observation.images.top",
            &json!({"dtype": "video", "shape": [4, 4, 3]}),
        );
        assert!(camera.kinds.is_empty());
    }

    #[test]
    fn declared_shapes_are_claims_not_allocations() {
        // From a fuzzed info.json: 4 GiB of column kinds, and an overflowing product.
        for shape in [json!([4_294_967_296_u64]), json!([u64::MAX, 2])] {
            let feature = parse_feature("action", &json!({"dtype": "float32", "shape": shape}));
            assert!(feature.kinds.len() <= MAX_DECLARED_DIMS);
            assert!(feature.declared_dims() >= MAX_DECLARED_DIMS);
        }
    }

    #[test]
    fn templates_fill_like_python() {
        let v2 = fill_template(
            "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet",
            &[
                ("episode_chunk", TemplateValue::Int(1)),
                ("episode_index", TemplateValue::Int(1042)),
            ],
        );
        assert_eq!(v2.as_deref(), Ok("data/chunk-001/episode_001042.parquet"));
        let v3 = fill_template(
            "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4",
            &[
                ("video_key", TemplateValue::Text("observation.images.top")),
                ("chunk_index", TemplateValue::Int(0)),
                ("file_index", TemplateValue::Int(12)),
            ],
        );
        assert_eq!(
            v3.as_deref(),
            Ok("videos/observation.images.top/chunk-000/file-012.mp4")
        );
        assert_eq!(
            fill_template("a/{n}.x", &[("n", TemplateValue::Int(7))]).as_deref(),
            Ok("a/7.x")
        );
        assert!(fill_template("a/{missing}.x", &[]).is_err());
        assert!(fill_template("a/{n:>5}.x", &[("n", TemplateValue::Int(7))]).is_err());
        assert!(fill_template("a/{n", &[("n", TemplateValue::Int(7))]).is_err());
        // A width from a hostile info.json: refused, not a panic or a gigabyte of zeros.
        for spec in ["0999999999d", "099999999999999999999999d", "033d"] {
            let template = format!("a/{{n:{spec}}}.x");
            assert!(fill_template(&template, &[("n", TemplateValue::Int(7))]).is_err());
        }
        assert!(fill_template("a/{n:032d}.x", &[("n", TemplateValue::Int(7))]).is_ok());
    }

    #[test]
    fn versions_and_splits() {
        let info = parse_info(&json!({
            "codebase_version": "v2.1", "fps": 30, "data_path": "d", "features": {},
            "splits": {"train": "0:90", "test": "90:100", "bad": "x"}
        }))
        .unwrap();
        assert_eq!(info.layout, Layout::V2);
        assert_eq!(info.chunks_size, 1000);
        assert_eq!(
            info.splits,
            vec![("test".to_owned(), 90, 100), ("train".to_owned(), 0, 90)]
        );
        assert_eq!(
            parse_info(&json!({"codebase_version": "v1.6", "data_path": "d", "features": {}}))
                .err(),
            Some(InfoProblem::Unsupported("v1.6".to_owned()))
        );
        assert!(matches!(
            parse_info(&json!({"codebase_version": "v3.0", "features": {}})),
            Err(InfoProblem::Invalid(_))
        ));
    }
}
