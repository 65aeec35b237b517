//! The dynamic value tree a decoded message becomes. It borrows from the message bytes (strings
//! and `uint8[]` blobs such as image data are not copied) and from its definition (field names).

use std::borrow::Cow;

use super::definition::MessageDef;

/// One decoded value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value<'a> {
    /// `bool`.
    Bool(bool),
    /// Signed integers.
    Int(i64),
    /// Unsigned integers, `byte`, `char`.
    UInt(u64),
    /// `float32` (widened) and `float64`.
    Float(f64),
    /// `string`, `wstring` (invalid UTF-8 replaced).
    Str(Cow<'a, str>),
    /// Arrays of `uint8`/`int8`/`byte`/`char`, as the raw bytes.
    Bytes(&'a [u8]),
    /// ROS 1 `time`, in nanoseconds.
    Time(i64),
    /// ROS 1 `duration`, in nanoseconds.
    Duration(i64),
    /// Arrays of anything else.
    Array(Vec<Value<'a>>),
    /// A nested message.
    Struct(Struct<'a>),
}

/// A decoded message: its definition and one value per field.
#[derive(Debug, Clone, PartialEq)]
pub struct Struct<'a> {
    /// The definition it was decoded with.
    pub def: &'a MessageDef,
    /// Values, in the order of `def.fields`.
    pub values: Vec<Value<'a>>,
}

impl<'a> Struct<'a> {
    /// The value of field `name`.
    pub fn get(&self, name: &str) -> Option<&Value<'a>> {
        self.def
            .field_index(name)
            .and_then(|index| self.values.get(index))
    }

    /// The nested message in field `name`.
    pub fn child(&self, name: &str) -> Option<&Struct<'a>> {
        self.get(name).and_then(Value::as_struct)
    }

    /// Field `name` as a number.
    pub fn f64(&self, name: &str) -> Option<f64> {
        self.get(name).and_then(Value::as_f64)
    }

    /// Follows a dotted path, `header.stamp`.
    pub fn path(&self, path: &str) -> Option<&Value<'a>> {
        let mut parts = path.split('.');
        let mut value = self.get(parts.next()?)?;
        for part in parts {
            value = value.as_struct()?.get(part)?;
        }
        Some(value)
    }
}

impl<'a> Value<'a> {
    /// Any number (integers converted, booleans as 0/1).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Self::Float(value) => Some(*value),
            Self::Int(value) => Some(*value as f64),
            Self::UInt(value) => Some(*value as f64),
            Self::Bool(value) => Some(f64::from(u8::from(*value))),
            _ => None,
        }
    }

    /// A string.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Self::Str(text) => Some(text),
            _ => None,
        }
    }

    /// A byte blob.
    pub fn as_bytes(&self) -> Option<&'a [u8]> {
        match self {
            Self::Bytes(bytes) => Some(bytes),
            _ => None,
        }
    }

    /// A nested message.
    pub fn as_struct(&self) -> Option<&Struct<'a>> {
        match self {
            Self::Struct(inner) => Some(inner),
            _ => None,
        }
    }

    /// The elements of an array (empty for anything else).
    pub fn items(&self) -> &[Value<'a>] {
        match self {
            Self::Array(items) => items,
            _ => &[],
        }
    }

    /// An array of numbers (byte arrays included) as `f64`; non-numbers become NaN.
    pub fn floats(&self) -> Vec<f64> {
        match self {
            Self::Bytes(bytes) => bytes.iter().map(|&byte| f64::from(byte)).collect(),
            _ => self
                .items()
                .iter()
                .map(|item| item.as_f64().unwrap_or(f64::NAN))
                .collect(),
        }
    }

    /// An array of strings.
    pub fn strings(&self) -> Vec<String> {
        self.items()
            .iter()
            .map(|item| item.as_str().unwrap_or_default().to_owned())
            .collect()
    }

    /// A stamp in nanoseconds: ROS 1 `time`, or ROS 2 `builtin_interfaces/Time` (`sec`,
    /// `nanosec`); also accepts the ROS 1 `secs`/`nsecs` spelling.
    pub fn stamp_nanos(&self) -> Option<i64> {
        match self {
            Self::Time(nanos) | Self::Duration(nanos) => Some(*nanos),
            Self::Struct(inner) => {
                let secs = inner.get("sec").or_else(|| inner.get("secs"))?.as_f64()?;
                let nanos = inner
                    .get("nanosec")
                    .or_else(|| inner.get("nsecs"))?
                    .as_f64()?;
                Some(secs as i64 * 1_000_000_000 + nanos as i64)
            }
            _ => None,
        }
    }
}
