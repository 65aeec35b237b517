//! Schema-driven decoding of serialised ROS messages into a [`Value`] tree.
//!
//! Why hand-written: the only crate that decodes ROS 2 messages from their definition text,
//! `ros2_message` 0.0.5, fails on `sensor_msgs/JointState` (`UnexpectedEof` inside `string[]
//! name`, see shared/docs/rust-deps.md §4), and serde-based CDR crates (`cdr`,
//! `cdr-encoding`) need a Rust struct per message type, which cannot cover the arbitrary types
//! a bag holds. The wire formats are small:
//!
//! - **CDR** (ROS 2): a 4-byte encapsulation header (`0x00 0x01` little-endian, `0x00 0x00`
//!   big-endian; XCDR2 `0x06`/`0x07` caps alignment at 4), then every primitive aligned to its
//!   size *relative to the end of that header*; strings are a `uint32` length that counts a
//!   trailing NUL; sequences a `uint32` count; fixed arrays have no count; a message without
//!   fields is one padding byte.
//! - **ROS 1**: packed little-endian with no alignment, `uint32`-length strings (no NUL) and
//!   arrays, `time`/`duration` as two 32-bit words.
//!
//! Corrupt input never panics: every read is bounds-checked and returns [`DecodeError`];
//! lengths are checked against the bytes left before anything is allocated.

use std::borrow::Cow;

use super::definition::{Arity, BaseType, MessageSet, Primitive};
use super::value::{Struct, Value};

/// Nesting deeper than this is a cyclic or hostile definition.
const MAX_DEPTH: usize = 64;
/// The most elements of zero bytes (empty messages) one array may hold.
const MAX_EMPTY_ELEMENTS: usize = 1 << 16;

/// The serialisation of a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wire {
    /// ROS 2 CDR (the encapsulation header says the byte order).
    Cdr,
    /// ROS 1 serialisation.
    Ros1,
}

/// Why a message could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The bytes end before the definition does.
    #[error("message ends at byte {len} while reading field `{field}` (needs {needed} more bytes)")]
    Truncated {
        /// The field being read.
        field: String,
        /// Message length.
        len: usize,
        /// Bytes missing.
        needed: usize,
    },
    /// An encapsulation kind this decoder does not read.
    #[error(
        "CDR encapsulation kind {kind:#04x} is not plain CDR (parameter-list CDR is not supported)"
    )]
    Encapsulation {
        /// The kind byte.
        kind: u8,
    },
    /// A length prefix larger than the message.
    #[error("field `{field}` declares {count} elements but only {left} bytes are left")]
    BadLength {
        /// The field.
        field: String,
        /// Declared count.
        count: u64,
        /// Bytes left.
        left: usize,
    },
    /// The definition nests too deeply (cyclic).
    #[error("the message definition nests more than {MAX_DEPTH} levels deep")]
    TooDeep,
}

struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    /// Alignment origin (CDR: after the encapsulation header).
    origin: usize,
    little_endian: bool,
    /// Largest alignment (8 for CDR, 4 for XCDR2, 1 for ROS 1).
    max_align: usize,
    wire: Wire,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, field: &str) -> Result<&'a [u8], DecodeError> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&end| end <= self.data.len());
        match end.and_then(|end| self.data.get(self.pos..end)) {
            Some(bytes) => {
                self.pos += n;
                Ok(bytes)
            }
            None => Err(DecodeError::Truncated {
                field: field.to_owned(),
                len: self.data.len(),
                needed: (self.pos + n).saturating_sub(self.data.len()),
            }),
        }
    }

    fn align(&mut self, size: usize) {
        let align = size.min(self.max_align);
        if align > 1 {
            let offset = (self.pos - self.origin) % align;
            if offset != 0 {
                self.pos = (self.pos + align - offset).min(self.data.len());
            }
        }
    }

    fn left(&self) -> usize {
        self.data.len().saturating_sub(self.pos)
    }

    fn array<const N: usize>(&mut self, field: &str) -> Result<[u8; N], DecodeError> {
        self.align(N);
        let bytes = self.take(N, field)?;
        let mut out = [0_u8; N];
        out.copy_from_slice(bytes);
        if !self.little_endian {
            out.reverse();
        }
        Ok(out)
    }

    fn u32(&mut self, field: &str) -> Result<u32, DecodeError> {
        self.array::<4>(field).map(u32::from_le_bytes)
    }

    /// A `uint32` element count, refused when the elements cannot fit in the bytes left (each
    /// takes at least `min_element` bytes; nested messages may take none, so their count is
    /// only capped, to bound the work a hostile length can cause).
    fn count(&mut self, field: &str, min_element: usize) -> Result<usize, DecodeError> {
        let count = self.u32(field)? as usize;
        self.fits(field, count, min_element)
    }

    /// `count` when `count` elements of at least `min_element` bytes fit in what is left (an
    /// element of 0 bytes, a message that may be empty, is bounded by a fixed cap instead): a
    /// count read from the bytes or the definition is never trusted beyond them.
    fn fits(&self, field: &str, count: usize, min_element: usize) -> Result<usize, DecodeError> {
        let left = self.left();
        let fits = if min_element == 0 {
            count <= left.max(1 << 16)
        } else {
            count
                .checked_mul(min_element)
                .is_some_and(|bytes| bytes <= left)
        };
        if !fits {
            return Err(DecodeError::BadLength {
                field: field.to_owned(),
                count: count as u64,
                left,
            });
        }
        Ok(count)
    }

    fn string(&mut self, field: &str) -> Result<Cow<'a, str>, DecodeError> {
        let len = self.count(field, 1)?;
        let mut bytes = self.take(len, field)?;
        if self.wire == Wire::Cdr
            && let Some(stripped) = bytes.strip_suffix(&[0])
        {
            bytes = stripped;
        }
        Ok(String::from_utf8_lossy(bytes))
    }

    fn wstring(&mut self, field: &str) -> Result<Cow<'a, str>, DecodeError> {
        let len = self.count(field, 2)?;
        let bytes = self.take(len * 2, field)?;
        let units: Vec<u16> = bytes
            .chunks_exact(2)
            .map(|pair| match pair {
                [a, b] if self.little_endian => u16::from_le_bytes([*a, *b]),
                [a, b] => u16::from_be_bytes([*a, *b]),
                _ => 0,
            })
            .take_while(|&unit| unit != 0)
            .collect();
        Ok(Cow::Owned(String::from_utf16_lossy(&units)))
    }

    fn primitive(&mut self, primitive: Primitive, field: &str) -> Result<Value<'a>, DecodeError> {
        Ok(match primitive {
            Primitive::Bool => Value::Bool(self.array::<1>(field)?[0] != 0),
            Primitive::Byte | Primitive::U8 | Primitive::Char => {
                Value::UInt(u64::from(self.array::<1>(field)?[0]))
            }
            Primitive::I8 => Value::Int(i64::from(i8::from_le_bytes(self.array::<1>(field)?))),
            Primitive::I16 => Value::Int(i64::from(i16::from_le_bytes(self.array::<2>(field)?))),
            Primitive::U16 => Value::UInt(u64::from(u16::from_le_bytes(self.array::<2>(field)?))),
            Primitive::I32 => Value::Int(i64::from(i32::from_le_bytes(self.array::<4>(field)?))),
            Primitive::U32 => Value::UInt(u64::from(self.u32(field)?)),
            Primitive::I64 => Value::Int(i64::from_le_bytes(self.array::<8>(field)?)),
            Primitive::U64 => Value::UInt(u64::from_le_bytes(self.array::<8>(field)?)),
            Primitive::F32 => Value::Float(f64::from(f32::from_le_bytes(self.array::<4>(field)?))),
            Primitive::F64 => Value::Float(f64::from_le_bytes(self.array::<8>(field)?)),
            Primitive::String => Value::Str(self.string(field)?),
            Primitive::WString => Value::Str(self.wstring(field)?),
            Primitive::Time => {
                let secs = self.u32(field)?;
                let nanos = self.u32(field)?;
                Value::Time(i64::from(secs) * 1_000_000_000 + i64::from(nanos))
            }
            Primitive::Duration => {
                let secs = i32::from_le_bytes(self.array::<4>(field)?);
                let nanos = i32::from_le_bytes(self.array::<4>(field)?);
                Value::Duration(i64::from(secs) * 1_000_000_000 + i64::from(nanos))
            }
        })
    }
}

/// Decodes one message of `set`'s root type.
pub fn decode<'a>(
    set: &'a MessageSet,
    wire: Wire,
    data: &'a [u8],
) -> Result<Struct<'a>, DecodeError> {
    let mut reader = match wire {
        Wire::Ros1 => Reader {
            data,
            pos: 0,
            origin: 0,
            little_endian: true,
            max_align: 1,
            wire,
        },
        Wire::Cdr => {
            let header = data.get(..4).ok_or(DecodeError::Truncated {
                field: "CDR encapsulation header".to_owned(),
                len: data.len(),
                needed: 4 - data.len().min(4),
            })?;
            let kind = header.get(1).copied().unwrap_or(0);
            let (little_endian, max_align) = match kind {
                0x00 => (false, 8),
                0x01 => (true, 8),
                0x06 => (false, 4),
                0x07 => (true, 4),
                _ => return Err(DecodeError::Encapsulation { kind }),
            };
            Reader {
                data,
                pos: 4,
                origin: 4,
                little_endian,
                max_align,
                wire,
            }
        }
    };
    message(set, set.root, &mut reader, 0)
}

fn message<'a>(
    set: &'a MessageSet,
    index: usize,
    reader: &mut Reader<'a>,
    depth: usize,
) -> Result<Struct<'a>, DecodeError> {
    if depth > MAX_DEPTH {
        return Err(DecodeError::TooDeep);
    }
    let Some(def) = set.defs.get(index) else {
        return Err(DecodeError::TooDeep);
    };
    if def.fields.is_empty() && reader.wire == Wire::Cdr {
        // rosidl gives empty messages one `uint8 structure_needs_at_least_one_member`.
        let _padding = reader.take(1, "structure_needs_at_least_one_member");
    }
    let mut values = Vec::with_capacity(def.fields.len());
    for field in &def.fields {
        let name = field.name.as_str();
        let value = match (field.base, field.arity) {
            (BaseType::Primitive(primitive), Arity::Single) => reader.primitive(primitive, name)?,
            (BaseType::Message(inner), Arity::Single) => {
                Value::Struct(message(set, inner, reader, depth + 1)?)
            }
            (base, arity) => {
                let min_element = match base {
                    BaseType::Primitive(primitive) => primitive.size().unwrap_or(4),
                    BaseType::Message(_) => 0,
                };
                let count = match arity {
                    Arity::Fixed(count) => reader.fits(name, count, min_element)?,
                    _ => reader.count(name, min_element)?,
                };
                match base {
                    BaseType::Primitive(primitive) if primitive.is_octet() => {
                        Value::Bytes(reader.take(count, name)?)
                    }
                    BaseType::Primitive(primitive) => {
                        let mut items = Vec::with_capacity(count.min(reader.left()));
                        for _ in 0..count {
                            items.push(reader.primitive(primitive, name)?);
                        }
                        Value::Array(items)
                    }
                    BaseType::Message(inner) => {
                        // Elements that take no bytes (`pkg/Empty[4000000000]`) cannot be
                        // bounded by the bytes left: at most MAX_EMPTY_ELEMENTS of them.
                        let mut items = Vec::with_capacity(count.min(reader.left()));
                        let mut empty = 0_usize;
                        for _ in 0..count {
                            let before = reader.left();
                            items.push(Value::Struct(message(set, inner, reader, depth + 1)?));
                            if reader.left() == before {
                                empty += 1;
                                if empty > MAX_EMPTY_ELEMENTS {
                                    return Err(DecodeError::BadLength {
                                        field: name.to_owned(),
                                        count: count as u64,
                                        left: reader.left(),
                                    });
                                }
                            }
                        }
                        Value::Array(items)
                    }
                }
            }
        };
        values.push(value);
    }
    Ok(Struct { def, values })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::definition::parse;

    /// A `JointState` serialised by hand following the CDR rules (7-byte name forces padding).
    fn joint_state_cdr(little: bool) -> Vec<u8> {
        let mut out = vec![0, u8::from(little), 0, 0];
        let u32b = |v: u32| {
            if little {
                v.to_le_bytes()
            } else {
                v.to_be_bytes()
            }
        };
        out.extend(u32b(5)); // sec (int32)
        out.extend(u32b(7)); // nanosec
        out.extend(u32b(5)); // frame_id "base" + NUL
        out.extend(b"base\0");
        out.extend([0, 0, 0]); // align to 4
        out.extend(u32b(2)); // 2 names
        out.extend(u32b(3));
        out.extend(b"j1\0");
        out.push(0); // align
        out.extend(u32b(8));
        out.extend(b"joint_2\0");
        out.extend(u32b(2)); // 2 positions
        // now at offset (relative to 4): 4+4+4+5+3+4+4+3+1+4+8+4 = 48 → 8-aligned already
        for v in [0.5_f64, -1.25] {
            out.extend(if little {
                v.to_le_bytes()
            } else {
                v.to_be_bytes()
            });
        }
        out.extend(u32b(0)); // velocity empty
        out.extend(u32b(0)); // effort empty
        out
    }

    const JOINT_STATE: &str = "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n================\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n";

    #[test]
    fn decodes_cdr_joint_state_both_byte_orders() {
        let set = parse("sensor_msgs/msg/JointState", JOINT_STATE).unwrap();
        for little in [true, false] {
            let data = joint_state_cdr(little);
            let msg = decode(&set, Wire::Cdr, &data).unwrap();
            let names: Vec<String> = msg.get("name").unwrap().strings();
            assert_eq!(names, ["j1", "joint_2"]);
            assert_eq!(msg.get("position").unwrap().floats(), [0.5, -1.25]);
            let header = msg.get("header").unwrap().as_struct().unwrap();
            assert_eq!(header.get("frame_id").unwrap().as_str(), Some("base"));
            assert_eq!(
                header.get("stamp").unwrap().stamp_nanos(),
                Some(5_000_000_007)
            );
        }
    }

    #[test]
    fn corrupt_bytes_are_errors_not_panics() {
        let set = parse("sensor_msgs/msg/JointState", JOINT_STATE).unwrap();
        let data = joint_state_cdr(true);
        for cut in 0..data.len() {
            assert!(
                decode(&set, Wire::Cdr, &data[..cut]).is_err(),
                "cut at {cut}"
            );
        }
        let mut huge = data.clone();
        huge[24..28].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(decode(&set, Wire::Cdr, &huge).is_err());
        let mut flipped = data;
        for i in 0..flipped.len() {
            flipped[i] ^= 0xA5;
            let _ = decode(&set, Wire::Cdr, &flipped);
            let _ = decode(&set, Wire::Ros1, &flipped);
        }
        assert_eq!(
            decode(&set, Wire::Cdr, &[0, 2, 0, 0]),
            Err(DecodeError::Encapsulation { kind: 2 })
        );
    }

    #[test]
    fn decodes_ros1_packed() {
        let set = parse(
            "geometry_msgs/PointStamped",
            "Header header\nPoint point\n=====\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n=====\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n",
        )
        .unwrap();
        let mut data = Vec::new();
        data.extend(9_u32.to_le_bytes());
        data.extend(2_u32.to_le_bytes());
        data.extend(500_u32.to_le_bytes());
        data.extend(3_u32.to_le_bytes());
        data.extend(b"map");
        for v in [1.0_f64, 2.0, 3.0] {
            data.extend(v.to_le_bytes());
        }
        let msg = decode(&set, Wire::Ros1, &data).unwrap();
        let header = msg.get("header").unwrap().as_struct().unwrap();
        assert_eq!(
            header.get("stamp").unwrap().stamp_nanos(),
            Some(2_000_000_500)
        );
        let point = msg.get("point").unwrap().as_struct().unwrap();
        assert_eq!(point.get("z").unwrap().as_f64(), Some(3.0));
    }

    #[test]
    fn fixed_arrays_bytes_and_empty_messages() {
        let set = parse(
            "p/T",
            "float64[2] k\nuint8[] data\nEmpty e\nuint8 tail\n===\nMSG: p/Empty\n",
        )
        .unwrap();
        let mut data = vec![0, 1, 0, 0];
        data.extend(1.5_f64.to_le_bytes());
        data.extend(2.5_f64.to_le_bytes());
        data.extend(3_u32.to_le_bytes());
        data.extend([7, 8, 9]);
        data.push(0); // the empty message's padding byte
        data.push(42);
        let msg = decode(&set, Wire::Cdr, &data).unwrap();
        assert_eq!(msg.get("k").unwrap().floats(), [1.5, 2.5]);
        assert_eq!(msg.get("data").unwrap().as_bytes(), Some(&[7_u8, 8, 9][..]));
        assert_eq!(msg.get("tail").unwrap().as_f64(), Some(42.0));
    }

    #[test]
    fn array_bounds_are_bounded_by_the_bytes_left() {
        // From fuzzing: `pkg/Empty[4000000000]` passed 6 GiB (ROS 1 and MCAP). A fixed array of
        // empty messages is capped; one of primitives needs its bytes.
        for text in [
            "Empty[4000000000] e\n===\nMSG: p/Empty\n",
            "Empty[70000] e\n===\nMSG: p/Empty\n",
            "float64[4000000000] x\n",
            "Empty[] e\n===\nMSG: p/Empty\n",
        ] {
            let set = parse("p/T", text).unwrap();
            // A sequence count of 2^32 - 1 for the last one; nothing for the fixed ones.
            let data = u32::MAX.to_le_bytes();
            assert!(decode(&set, Wire::Ros1, &data).is_err(), "{text}");
        }
    }
}
