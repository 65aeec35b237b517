//! `tf.train.Example` (tensorflow/core/example/example.proto and feature.proto), written out as
//! prost structs: six messages do not justify `protoc`, `prost-build` and a build script.

use std::collections::BTreeMap;

/// One record: a map from feature name to a list of values.
#[derive(Clone, PartialEq, prost::Message)]
pub(crate) struct Example {
    /// The features.
    #[prost(message, optional, tag = "1")]
    pub features: Option<Features>,
}

/// Feature name → feature (a `BTreeMap` so that everything built from it is ordered).
#[derive(Clone, PartialEq, prost::Message)]
pub(crate) struct Features {
    /// The map.
    #[prost(btree_map = "string, message", tag = "1")]
    pub feature: BTreeMap<String, Feature>,
}

/// One feature: a list of bytes, floats or 64-bit integers.
#[derive(Clone, PartialEq, prost::Message)]
pub(crate) struct Feature {
    /// Which list, if any.
    #[prost(oneof = "Kind", tags = "1, 2, 3")]
    pub kind: Option<Kind>,
}

/// The three list types.
#[derive(Clone, PartialEq, prost::Oneof)]
pub(crate) enum Kind {
    /// Strings and encoded images.
    #[prost(message, tag = "1")]
    Bytes(BytesList),
    /// `float32` values.
    #[prost(message, tag = "2")]
    Float(FloatList),
    /// `int64` values (TFDS stores `bool` and all integer dtypes here).
    #[prost(message, tag = "3")]
    Int64(Int64List),
}

/// A list of byte strings.
#[derive(Clone, PartialEq, prost::Message)]
pub(crate) struct BytesList {
    /// The values.
    #[prost(bytes = "vec", repeated, tag = "1")]
    pub value: Vec<Vec<u8>>,
}

/// A list of floats.
#[derive(Clone, PartialEq, prost::Message)]
pub(crate) struct FloatList {
    /// The values.
    #[prost(float, repeated, tag = "1")]
    pub value: Vec<f32>,
}

/// A list of 64-bit integers.
#[derive(Clone, PartialEq, prost::Message)]
pub(crate) struct Int64List {
    /// The values.
    #[prost(int64, repeated, tag = "1")]
    pub value: Vec<i64>,
}
