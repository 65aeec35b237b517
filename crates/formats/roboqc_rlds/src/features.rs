//! `features.json`: the TFDS description of every feature, flattened to the keys the records use
//! (`steps/observation/state`, `episode_metadata/file_path`).
//!
//! TFDS nests `FeaturesDict`s (`featuresDict.features`), step sequences (`sequence.feature`,
//! the RLDS `steps`), tensors and scalars (`tensor`: shape, dtype, encoding), images (`image`:
//! shape, dtype, `encodingFormat`) and text (`text`). A record joins the nested names with `/`.

use serde_json::Value;

/// What kind of feature TFDS declares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FeatureClass {
    /// A tensor or scalar (`Tensor`, `Scalar`).
    Tensor,
    /// An encoded image (`Image`).
    Image,
    /// A string (`Text`).
    Text,
}

/// One leaf feature.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct FeatureSpec {
    /// The key in the record: `steps/action`, `episode_metadata/episode_id`.
    pub key: String,
    /// Whether it is one value per step (inside the `steps` sequence).
    pub per_step: bool,
    /// Tensor, image or text.
    pub class: FeatureClass,
    /// Declared per-step shape; `None` for a dimension TFDS leaves open (`-1`).
    pub shape: Vec<Option<usize>>,
    /// Declared dtype (`float32`, `bool`, `uint8`).
    pub dtype: String,
    /// Tensor `encoding` (`none`, `bytes`, `zlib`) or image `encodingFormat` (`jpeg`, `png`).
    pub encoding: Option<String>,
    /// The free-text description, kept for messages.
    pub description: Option<String>,
}

impl FeatureSpec {
    /// The number of values per step, when every dimension is known.
    pub fn values_per_step(&self) -> Option<usize> {
        self.shape
            .iter()
            .try_fold(1_usize, |acc, dim| dim.map(|dim| acc.saturating_mul(dim)))
    }

    /// The declared shape with open dimensions as 0 (for `DeclaredShape`).
    pub fn shape_or_zero(&self) -> Vec<usize> {
        self.shape.iter().map(|dim| dim.unwrap_or(0)).collect()
    }
}

/// What `features.json` declares: the leaves, and the declared step count if fixed.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct FeatureTree {
    /// Every leaf, in the file's order.
    pub leaves: Vec<FeatureSpec>,
    /// The `steps` sequence's `length` when it is fixed (TFDS writes `-1` for variable).
    pub steps_length: Option<u64>,
}

impl FeatureTree {
    /// The leaf for a record key.
    pub fn get(&self, key: &str) -> Option<&FeatureSpec> {
        self.leaves.iter().find(|leaf| leaf.key == key)
    }
}

/// Flattens a parsed `features.json`. Unknown node types are skipped, not errors: the file only
/// helps the reader, the records are the truth.
pub(crate) fn parse_features(json: &Value) -> FeatureTree {
    let mut tree = FeatureTree::default();
    walk(json, "", false, &mut tree);
    tree
}

fn walk(node: &Value, key: &str, per_step: bool, tree: &mut FeatureTree) {
    if let Some(children) = node
        .get("featuresDict")
        .and_then(|dict| dict.get("features"))
        .and_then(Value::as_object)
    {
        for (name, child) in children {
            let child_key = if key.is_empty() {
                name.clone()
            } else {
                format!("{key}/{name}")
            };
            walk(child, &child_key, per_step, tree);
        }
        return;
    }
    if let Some(sequence) = node.get("sequence") {
        if let Some(length) = sequence.get("length").and_then(number)
            && length > 0
            && key == "steps"
        {
            tree.steps_length = Some(length as u64);
        }
        if let Some(feature) = sequence.get("feature") {
            walk(feature, key, true, tree);
        }
        return;
    }
    let description = node
        .get("description")
        .and_then(Value::as_str)
        .map(str::to_owned);
    let leaf = |class, spec: &Value, encoding_key: &str| FeatureSpec {
        key: key.to_owned(),
        per_step,
        class,
        shape: shape(spec),
        dtype: spec
            .get("dtype")
            .and_then(Value::as_str)
            .unwrap_or(if class == FeatureClass::Text {
                "string"
            } else {
                "unknown"
            })
            .to_owned(),
        encoding: spec
            .get(encoding_key)
            .and_then(Value::as_str)
            .map(str::to_owned),
        description: description.clone(),
    };
    if let Some(spec) = node.get("image") {
        tree.leaves
            .push(leaf(FeatureClass::Image, spec, "encodingFormat"));
    } else if let Some(spec) = node.get("tensor") {
        tree.leaves
            .push(leaf(FeatureClass::Tensor, spec, "encoding"));
    } else if let Some(spec) = node.get("text") {
        tree.leaves.push(leaf(FeatureClass::Text, spec, "encoding"));
    }
}

/// `shape.dimensions`, written by TFDS as strings (`["7"]`), sometimes as numbers.
fn shape(spec: &Value) -> Vec<Option<usize>> {
    spec.get("shape")
        .and_then(|shape| shape.get("dimensions"))
        .and_then(Value::as_array)
        .map(|dims| {
            dims.iter()
                .map(|dim| number(dim).filter(|n| *n >= 0).map(|n| n as usize))
                .collect()
        })
        .unwrap_or_default()
}

fn number(value: &Value) -> Option<i64> {
    value
        .as_i64()
        .or_else(|| value.as_str().and_then(|text| text.trim().parse().ok()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flattens_steps_and_metadata() {
        let json: Value = serde_json::from_str(
            r#"{"featuresDict": {"features": {
                "steps": {"sequence": {"length": "-1", "feature": {"featuresDict": {"features": {
                    "action": {"tensor": {"shape": {"dimensions": ["7"]}, "dtype": "float32", "encoding": "none"}},
                    "is_first": {"tensor": {"shape": {}, "dtype": "bool"}},
                    "observation": {"featuresDict": {"features": {
                        "image": {"image": {"shape": {"dimensions": ["64", "64", "3"]}, "dtype": "uint8", "encodingFormat": "jpeg"}},
                        "depth": {"tensor": {"shape": {"dimensions": ["-1", 4]}, "dtype": "float32"}}
                    }}},
                    "language_instruction": {"text": {}, "description": "Language Instruction."}
                }}}}},
                "episode_metadata": {"featuresDict": {"features": {
                    "file_path": {"text": {}}
                }}}
            }}}"#,
        )
        .unwrap();
        let tree = parse_features(&json);
        let action = tree.get("steps/action").unwrap();
        assert!(action.per_step);
        assert_eq!(action.values_per_step(), Some(7));
        assert_eq!(
            tree.get("steps/is_first").unwrap().values_per_step(),
            Some(1)
        );
        let image = tree.get("steps/observation/image").unwrap();
        assert_eq!(image.class, FeatureClass::Image);
        assert_eq!(image.encoding.as_deref(), Some("jpeg"));
        let depth = tree.get("steps/observation/depth").unwrap();
        assert_eq!(depth.shape, [None, Some(4)]);
        assert_eq!(depth.values_per_step(), None);
        let text = tree.get("steps/language_instruction").unwrap();
        assert_eq!(text.class, FeatureClass::Text);
        assert_eq!(text.dtype, "string");
        let path = tree.get("episode_metadata/file_path").unwrap();
        assert!(!path.per_step);
        assert_eq!(tree.steps_length, None);
    }
}
