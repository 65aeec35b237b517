//! `meta/episodes_stats.jsonl` (v2.1), decoded straight into what the reader keeps: per episode,
//! the flat per-dimension min/max of the features it compares with the data.
//!
//! Parsing every line into a `serde_json::Value` tree (a map, vectors and strings per feature
//! and statistic) was most of the time spent opening a large dataset. These visitors walk the
//! same JSON with the same `serde_json` parser and the same rules (a line that is not valid JSON
//! makes the whole file unusable; duplicate keys: the last one counts; numbers are read as
//! `Value::as_f64` reads them) but allocate only for the ranges they keep. Everything else
//! (means, stds, counts, image stats, other features) is skipped with `serde_json`'s
//! `deserialize_ignored_any`, which checks its syntax but does not convert its numbers, so the
//! files accepted are those `serde_json::Value` accepts except that a skipped field may hold a
//! number beyond `f64` or a lone UTF-16 surrogate escape: neither is anything roboqc reads.

use std::collections::BTreeMap;
use std::fmt;

use serde::de::{DeserializeSeed, Deserializer, Error, MapAccess, SeqAccess, Visitor};

use crate::meta::Ranges;

/// What one line says: `episode_index` (when a non-negative integer) and, when `stats` is an
/// object, the ranges of the wanted features that have flat numeric `min` and `max`.
#[derive(Debug, Default, PartialEq)]
pub(crate) struct StatsLine {
    pub index: Option<u64>,
    pub ranges: Option<Ranges>,
}

/// Parses one line; `wanted` names the features whose ranges are kept.
pub(crate) fn parse_line(line: &str, wanted: &[&str]) -> Result<StatsLine, serde_json::Error> {
    let mut deserializer = serde_json::Deserializer::from_str(line);
    let parsed = LineSeed { wanted }.deserialize(&mut deserializer)?;
    deserializer.end()?;
    Ok(parsed)
}

/// Visitor methods for the JSON types a visitor has no use for: it takes `$value` for them
/// (containers are walked, with every value parsed as `serde_json::Value` would parse it).
macro_rules! other_scalars {
    ($value:expr) => {
        fn visit_bool<E: Error>(self, _: bool) -> Result<Self::Value, E> {
            Ok($value)
        }
        fn visit_str<E: Error>(self, _: &str) -> Result<Self::Value, E> {
            Ok($value)
        }
        fn visit_unit<E: Error>(self) -> Result<Self::Value, E> {
            Ok($value)
        }
    };
}
macro_rules! other_numbers {
    ($value:expr) => {
        fn visit_i64<E: Error>(self, _: i64) -> Result<Self::Value, E> {
            Ok($value)
        }
        fn visit_u64<E: Error>(self, _: u64) -> Result<Self::Value, E> {
            Ok($value)
        }
        fn visit_f64<E: Error>(self, _: f64) -> Result<Self::Value, E> {
            Ok($value)
        }
    };
}
macro_rules! other_seq {
    ($value:expr) => {
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
            while seq.next_element_seed(Skip)?.is_some() {}
            Ok($value)
        }
    };
}
macro_rules! other_map {
    ($value:expr) => {
        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
            while map.next_key_seed(Skip)?.is_some() {
                map.next_value_seed(Skip)?;
            }
            Ok($value)
        }
    };
}

/// Any JSON value, parsed and dropped.
#[derive(Clone, Copy)]
struct Skip;

impl<'de> DeserializeSeed<'de> for Skip {
    type Value = ();
    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<(), D::Error> {
        // serde_json checks the skipped value's syntax without converting its numbers (most
        // of a stats line is means and stds) and calls `visit_unit`.
        deserializer.deserialize_ignored_any(self)
    }
}

impl<'de> Visitor<'de> for Skip {
    type Value = ();
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("any JSON value")
    }
    other_scalars!(());
    other_numbers!(());
    other_seq!(());
    other_map!(());
}

/// A map key: the position of the first of `choices` it equals, if any.
struct Key<'a> {
    choices: &'a [&'a str],
}

impl<'de> DeserializeSeed<'de> for Key<'_> {
    type Value = Option<usize>;
    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<Self::Value, D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Key<'_> {
    type Value = Option<usize>;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a key")
    }
    fn visit_str<E: Error>(self, key: &str) -> Result<Self::Value, E> {
        Ok(self.choices.iter().position(|choice| *choice == key))
    }
    fn visit_bool<E: Error>(self, _: bool) -> Result<Self::Value, E> {
        Ok(None)
    }
    fn visit_unit<E: Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }
    other_numbers!(None);
    other_seq!(None);
    other_map!(None);
}

struct LineSeed<'a> {
    wanted: &'a [&'a str],
}

impl<'de> DeserializeSeed<'de> for LineSeed<'_> {
    type Value = StatsLine;
    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<Self::Value, D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for LineSeed<'_> {
    type Value = StatsLine;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a stats line")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let mut line = StatsLine::default();
        while let Some(key) = map.next_key_seed(Key {
            choices: &["episode_index", "stats"],
        })? {
            match key {
                Some(0) => line.index = map.next_value_seed(Index)?,
                Some(_) => {
                    line.ranges = map.next_value_seed(Features {
                        wanted: self.wanted,
                    })?;
                }
                None => map.next_value_seed(Skip)?,
            }
        }
        Ok(line)
    }
    other_scalars!(StatsLine::default());
    other_numbers!(StatsLine::default());
    other_seq!(StatsLine::default());
}

/// `Value::as_u64`: non-negative integers only.
struct Index;

impl<'de> DeserializeSeed<'de> for Index {
    type Value = Option<u64>;
    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<Self::Value, D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Index {
    type Value = Option<u64>;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("an episode index")
    }
    fn visit_u64<E: Error>(self, value: u64) -> Result<Self::Value, E> {
        Ok(Some(value))
    }
    fn visit_i64<E: Error>(self, value: i64) -> Result<Self::Value, E> {
        Ok(u64::try_from(value).ok())
    }
    fn visit_f64<E: Error>(self, _: f64) -> Result<Self::Value, E> {
        Ok(None)
    }
    other_scalars!(None);
    other_seq!(None);
    other_map!(None);
}

/// `stats`: feature → statistics; `None` when it is not an object.
struct Features<'a> {
    wanted: &'a [&'a str],
}

impl<'de> DeserializeSeed<'de> for Features<'_> {
    type Value = Option<Ranges>;
    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<Self::Value, D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Features<'_> {
    type Value = Option<Ranges>;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("per-feature statistics")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let mut ranges = BTreeMap::new();
        while let Some(key) = map.next_key_seed(Key {
            choices: self.wanted,
        })? {
            let Some(name) = key.and_then(|position| self.wanted.get(position)) else {
                map.next_value_seed(Skip)?;
                continue;
            };
            // The last occurrence of a feature decides, as in a `serde_json::Map`.
            match map.next_value_seed(MinMax)? {
                Some(range) => ranges.insert((*name).to_owned(), range),
                None => ranges.remove(*name),
            };
        }
        Ok(Some(ranges))
    }
    other_scalars!(None);
    other_numbers!(None);
    other_seq!(None);
}

/// One feature's statistics: its flat `min` and `max`, when both are there.
struct MinMax;

impl<'de> DeserializeSeed<'de> for MinMax {
    type Value = Option<(Vec<f64>, Vec<f64>)>;
    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<Self::Value, D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for MinMax {
    type Value = Option<(Vec<f64>, Vec<f64>)>;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("feature statistics")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let (mut min, mut max) = (None, None);
        while let Some(key) = map.next_key_seed(Key {
            choices: &["min", "max"],
        })? {
            match key {
                Some(0) => min = Some(map.next_value_seed(Flat)?),
                Some(_) => max = Some(map.next_value_seed(Flat)?),
                None => map.next_value_seed(Skip)?,
            }
        }
        Ok(min.flatten().zip(max.flatten()))
    }
    other_scalars!(None);
    other_numbers!(None);
    other_seq!(None);
}

/// A number or an array of numbers (`flat_numbers`); `None` for anything else.
struct Flat;

impl<'de> DeserializeSeed<'de> for Flat {
    type Value = Option<Vec<f64>>;
    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<Self::Value, D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Flat {
    type Value = Option<Vec<f64>>;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("numbers")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut values = Some(Vec::with_capacity(seq.size_hint().unwrap_or(8)));
        while let Some(item) = seq.next_element_seed(Number)? {
            match (item, &mut values) {
                (Some(value), Some(values)) => values.push(value),
                _ => values = None,
            }
        }
        Ok(values)
    }
    fn visit_u64<E: Error>(self, value: u64) -> Result<Self::Value, E> {
        Ok(Some(vec![value as f64]))
    }
    fn visit_i64<E: Error>(self, value: i64) -> Result<Self::Value, E> {
        Ok(Some(vec![value as f64]))
    }
    fn visit_f64<E: Error>(self, value: f64) -> Result<Self::Value, E> {
        Ok(Some(vec![value]))
    }
    other_scalars!(None);
    other_map!(None);
}

/// `Value::as_f64` of one array item.
struct Number;

impl<'de> DeserializeSeed<'de> for Number {
    type Value = Option<f64>;
    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<Self::Value, D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Number {
    type Value = Option<f64>;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a number")
    }
    fn visit_u64<E: Error>(self, value: u64) -> Result<Self::Value, E> {
        Ok(Some(value as f64))
    }
    fn visit_i64<E: Error>(self, value: i64) -> Result<Self::Value, E> {
        Ok(Some(value as f64))
    }
    fn visit_f64<E: Error>(self, value: f64) -> Result<Self::Value, E> {
        Ok(Some(value))
    }
    other_scalars!(None);
    other_seq!(None);
    other_map!(None);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The `serde_json::Value` reading this module replaces, as `read_v2` did it.
    fn by_value(line: &str, wanted: &[&str]) -> Option<StatsLine> {
        let row: serde_json::Value = serde_json::from_str(line).ok()?;
        let flat = |value: &serde_json::Value| match value {
            serde_json::Value::Array(items) => {
                items.iter().map(serde_json::Value::as_f64).collect()
            }
            serde_json::Value::Number(number) => number.as_f64().map(|n| vec![n]),
            _ => None,
        };
        let ranges = match row.get("stats") {
            Some(serde_json::Value::Object(features)) => Some(
                features
                    .iter()
                    .filter(|(feature, _)| wanted.contains(&feature.as_str()))
                    .filter_map(|(feature, stat)| {
                        Some((
                            feature.clone(),
                            (flat(stat.get("min")?)?, flat(stat.get("max")?)?),
                        ))
                    })
                    .collect(),
            ),
            _ => None,
        };
        Some(StatsLine {
            index: row.get("episode_index").and_then(serde_json::Value::as_u64),
            ranges,
        })
    }

    #[test]
    fn same_as_parsing_values() {
        let wanted = ["action", "observation.state", "odd"];
        for line in [
            r#"{"episode_index": 3, "stats": {"action": {"min": [1, -2.5, 3e2], "max": [4, 5, 6], "mean": [0.1], "count": [300]}, "timestamp": {"min": 0.0, "max": 1.0}}}"#,
            r#"{"episode_index": 4, "stats": {"action": {"min": 0.5, "max": 7}, "observation.state": {"min": [[1]], "max": [2]}}}"#,
            r#"{"stats": {"action": {"min": [1], "max": [2]}, "action": {"min": [1]}}, "episode_index": 5}"#,
            r#"{"stats": {"action": {"min": [1]}, "action": {"min": [1], "max": ["x"]}, "odd": {"min": [-1], "max": [1], "min": [-2]}}, "episode_index": -1}"#,
            r#"{"episode_index": 2.0, "stats": [1, 2]}"#,
            r#"{"episode_index": 18446744073709551616, "stats": {"action": [1], "odd": null}}"#,
            r#"{"episode_index": 6, "episode_index": 7, "stats": {}, "stats": {"odd": {"max": [1], "min": [0], "std": {"a": [true, null, "s\u00e9"]}}}}"#,
            r"[1, 2, 3]",
            r#""text""#,
            r"null",
            r"42",
        ] {
            assert_eq!(
                parse_line(line, &wanted).ok(),
                by_value(line, &wanted),
                "{line}"
            );
        }
        for broken in [
            r#"{"episode_index": 1, "stats": {"action": {"min": [1e400], "max": [1]}}}"#,
            r#"{"episode_index": 1} trailing"#,
            r#"{"episode_index": 1, "stats": {"a": NaN}}"#,
            r#"{"episode_index": 1, "stats": {"a": [1, 2}}"#,
            r#"{"episode_index": 1, "stats": {"a": "\x"}}"#,
            r#"{"episode_index": 1,}"#,
        ] {
            assert!(parse_line(broken, &wanted).is_err(), "{broken}");
            assert!(by_value(broken, &wanted).is_none(), "{broken}");
        }
        // Values in skipped fields are checked for syntax only: a number beyond f64 or a lone
        // surrogate there (which `Value` rejects) leaves the line usable.
        for skipped in [
            r#"{"episode_index": 1, "stats": {"other": {"mean": [1e400]}}}"#,
            r#"{"episode_index": 1, "stats": {"a": "\ud800"}}"#,
        ] {
            assert!(by_value(skipped, &wanted).is_none(), "{skipped}");
            let line = parse_line(skipped, &wanted).unwrap();
            assert_eq!(line.index, Some(1), "{skipped}");
            assert_eq!(line.ranges, Some(BTreeMap::new()), "{skipped}");
        }
    }
}
