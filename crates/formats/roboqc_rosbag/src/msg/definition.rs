//! ROS message definitions as bags embed them: the ROS 2 `ros2msg` text of MCAP schema records
//! and rosbag2 `.db3` files, and the ROS 1 `message_definition` of connection headers.
//!
//! Both are the `.msg` grammar: one `type name` per line, `#` comments, constants
//! (`int32 X=1`), ROS 2 default values (`int32 x 5`, ignored here), and the dependencies
//! appended after a line of `=` as `MSG: pkg/Type` sections. Types are resolved once, when the
//! definition is parsed, to indices into [`MessageSet::defs`], so decoding never looks a name up.

/// A field's primitive type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Primitive {
    /// `bool`
    Bool,
    /// `byte` (ROS 1: `int8`; ROS 2: an octet)
    Byte,
    /// `char` (ROS 1: `uint8`; ROS 2: an 8-bit character)
    Char,
    /// `int8`
    I8,
    /// `uint8`
    U8,
    /// `int16`
    I16,
    /// `uint16`
    U16,
    /// `int32`
    I32,
    /// `uint32`
    U32,
    /// `int64`
    I64,
    /// `uint64`
    U64,
    /// `float32`
    F32,
    /// `float64`
    F64,
    /// `string` (optionally bounded `string<=N`; the bound does not change the wire format)
    String,
    /// `wstring`
    WString,
    /// ROS 1 `time`: `uint32` seconds + `uint32` nanoseconds
    Time,
    /// ROS 1 `duration`: `int32` seconds + `int32` nanoseconds
    Duration,
}

impl Primitive {
    fn parse(name: &str) -> Option<Self> {
        let base = name.split("<=").next().unwrap_or(name);
        Some(match base {
            "bool" => Self::Bool,
            "byte" => Self::Byte,
            "char" => Self::Char,
            "int8" => Self::I8,
            "uint8" => Self::U8,
            "int16" => Self::I16,
            "uint16" => Self::U16,
            "int32" => Self::I32,
            "uint32" => Self::U32,
            "int64" => Self::I64,
            "uint64" => Self::U64,
            "float32" => Self::F32,
            "float64" => Self::F64,
            "string" => Self::String,
            "wstring" => Self::WString,
            "time" => Self::Time,
            "duration" => Self::Duration,
            _ => return None,
        })
    }

    /// Size on the wire (and CDR alignment) of a fixed-size primitive; `None` for strings.
    pub(crate) fn size(self) -> Option<usize> {
        Some(match self {
            Self::Bool | Self::Byte | Self::Char | Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::I64 | Self::U64 | Self::F64 | Self::Time | Self::Duration => 8,
            Self::String | Self::WString => return None,
        })
    }

    /// Whether an array of this type is kept as raw bytes (`uint8[]` image data and the like).
    pub(crate) fn is_octet(self) -> bool {
        matches!(self, Self::Byte | Self::Char | Self::I8 | Self::U8)
    }
}

/// The element type of a field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BaseType {
    /// A primitive.
    Primitive(Primitive),
    /// A nested message: index into [`MessageSet::defs`].
    Message(usize),
}

/// Whether a field is a single value or an array, and of which length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arity {
    /// One value.
    Single,
    /// `T[N]`: exactly N values, no length prefix.
    Fixed(usize),
    /// `T[]` or `T[<=N]`: a `uint32` count, then the values.
    Sequence,
}

/// One field of a message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Field {
    /// The field's name.
    pub name: String,
    /// Element type.
    pub base: BaseType,
    /// Single, fixed array or sequence.
    pub arity: Arity,
}

/// One message type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MessageDef {
    /// Normalised name, `pkg/Type` (ROS 2's `/msg/` removed).
    pub name: String,
    /// Fields, in wire order.
    pub fields: Vec<Field>,
}

impl MessageDef {
    /// Position of the field called `name`.
    pub fn field_index(&self, name: &str) -> Option<usize> {
        self.fields.iter().position(|field| field.name == name)
    }
}

/// A top-level message type with all the types it uses, resolved.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MessageSet {
    /// All definitions; the top-level type is [`MessageSet::root`].
    pub defs: Vec<MessageDef>,
    /// Index of the top-level type.
    pub root: usize,
}

/// A definition that does not parse or refers to a type it does not define.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DefinitionError {
    /// A line that is not `type name`.
    #[error("line {line} of the definition of {message} is not `type name`: `{text}`")]
    BadLine {
        /// The message whose section holds the line.
        message: String,
        /// 1-based line number in the whole definition text.
        line: usize,
        /// The line.
        text: String,
    },
    /// A field type that the definition does not define.
    #[error("{message} uses type {missing}, which its definition does not include")]
    MissingType {
        /// The message using it.
        message: String,
        /// The type.
        missing: String,
    },
    /// An array length that is not a number.
    #[error("bad array length in `{text}` (message {message})")]
    BadArray {
        /// The message.
        message: String,
        /// The type text.
        text: String,
    },
}

/// Normalises `pkg/msg/Type` to `pkg/Type` (ROS 1 and MCAP's `MSG:` lines use the short form).
pub fn normalise_type_name(name: &str) -> String {
    let name = name.trim();
    let mut parts: Vec<&str> = name.split('/').collect();
    if parts.len() == 3 && matches!(parts.get(1), Some(&"msg")) {
        parts.remove(1);
    }
    parts.join("/")
}

/// Unresolved field, while sections are parsed.
struct RawField {
    name: String,
    type_name: String,
    arity: Arity,
}

/// Parses `text`, the definition of `root_type` followed by its dependencies.
pub fn parse(root_type: &str, text: &str) -> Result<MessageSet, DefinitionError> {
    let root_name = normalise_type_name(root_type);
    let mut sections: Vec<(String, Vec<RawField>)> = vec![(root_name.clone(), Vec::new())];
    for (number, raw_line) in text.lines().enumerate() {
        let line = raw_line.trim();
        if line.starts_with("===") {
            continue;
        }
        if let Some(rest) = line.strip_prefix("MSG:") {
            sections.push((normalise_type_name(rest), Vec::new()));
            continue;
        }
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let Some((current, fields)) = sections.last_mut() else {
            continue;
        };
        let bad_line = || DefinitionError::BadLine {
            message: current.clone(),
            line: number + 1,
            text: raw_line.to_owned(),
        };
        let mut tokens = line.split_whitespace();
        let (Some(type_text), Some(name_text)) = (tokens.next(), tokens.next()) else {
            return Err(bad_line());
        };
        // `int32 X=1`, `int32 X =1`, `string S = "a"`: constants are not on the wire.
        let third = tokens.next();
        if name_text.contains('=') || third.is_some_and(|token| token.starts_with('=')) {
            continue;
        }
        let name = name_text.split('#').next().unwrap_or(name_text);
        if name.is_empty() || type_text.starts_with('#') {
            return Err(bad_line());
        }
        let (type_name, arity) =
            split_arity(type_text).ok_or_else(|| DefinitionError::BadArray {
                message: current.clone(),
                text: type_text.to_owned(),
            })?;
        fields.push(RawField {
            name: name.to_owned(),
            type_name: type_name.to_owned(),
            arity,
        });
    }
    resolve(&root_name, sections)
}

/// `float64[3]` → (`float64`, Fixed(3)); `int32[]`/`int32[<=5]` → Sequence.
fn split_arity(text: &str) -> Option<(&str, Arity)> {
    let Some(open) = text.rfind('[') else {
        return Some((text, Arity::Single));
    };
    let base = text.get(..open)?;
    let inner = text.get(open + 1..)?.strip_suffix(']')?;
    if inner.is_empty() || inner.starts_with("<=") {
        return Some((base, Arity::Sequence));
    }
    inner
        .parse()
        .ok()
        .map(|length| (base, Arity::Fixed(length)))
}

/// Definitions every bag relies on but some writers leave out of the text.
fn builtin_section(name: &str) -> Option<Vec<RawField>> {
    let field = |name: &str, type_name: &str| RawField {
        name: name.to_owned(),
        type_name: type_name.to_owned(),
        arity: Arity::Single,
    };
    Some(match name {
        "builtin_interfaces/Time" | "builtin_interfaces/Duration" => {
            vec![field("sec", "int32"), field("nanosec", "uint32")]
        }
        _ => return None,
    })
}

fn resolve(
    root_name: &str,
    mut sections: Vec<(String, Vec<RawField>)>,
) -> Result<MessageSet, DefinitionError> {
    // Every lookup goes through `Names` (hash maps, built once): a definition with 100k
    // sections resolved by scanning the section list per field took 40 s.
    let mut names = Names::default();
    for (index, (name, _)) in sections.iter().enumerate() {
        names.add(name, index);
    }
    // Names used but not defined that have a well-known definition are added (only two exist,
    // so this runs at most three passes).
    loop {
        let mut wanted = Vec::new();
        for (owner, fields) in &sections {
            for field in fields {
                if Primitive::parse(&field.type_name).is_none() {
                    let full = qualify(&field.type_name, owner);
                    if names.find(&full, &field.type_name).is_none() {
                        wanted.push(full);
                    }
                }
            }
        }
        let mut added = false;
        for name in wanted {
            if names.full.contains_key(&name) {
                continue;
            }
            if let Some(fields) = builtin_section(&name) {
                names.add(&name, sections.len());
                sections.push((name, fields));
                added = true;
            }
        }
        if !added {
            break;
        }
    }
    let mut defs = Vec::with_capacity(sections.len());
    for (owner, raw_fields) in sections {
        let mut fields = Vec::with_capacity(raw_fields.len());
        for raw in raw_fields {
            let base = if let Some(primitive) = Primitive::parse(&raw.type_name) {
                BaseType::Primitive(primitive)
            } else {
                let full = qualify(&raw.type_name, &owner);
                let index = names.find(&full, &raw.type_name).ok_or_else(|| {
                    DefinitionError::MissingType {
                        message: owner.clone(),
                        missing: full.clone(),
                    }
                })?;
                BaseType::Message(index)
            };
            fields.push(Field {
                name: raw.name,
                base,
                arity: raw.arity,
            });
        }
        defs.push(MessageDef {
            name: owner,
            fields,
        });
    }
    let root = names.full.get(root_name).copied().unwrap_or(0);
    Ok(MessageSet { defs, root })
}

/// Section names → index: by full name (the first section of a name wins), and by short name
/// when exactly one section has it.
#[derive(Default)]
struct Names {
    full: std::collections::HashMap<String, usize>,
    /// `None`: more than one section has this short name.
    short: std::collections::HashMap<String, Option<usize>>,
}

impl Names {
    fn add(&mut self, name: &str, index: usize) {
        if self.full.contains_key(name) {
            return;
        }
        self.full.insert(name.to_owned(), index);
        let short = name.rsplit('/').next().unwrap_or(name);
        self.short
            .entry(short.to_owned())
            .and_modify(|slot| *slot = None)
            .or_insert(Some(index));
    }

    /// Finds a definition by its full name, else by its short name when only one section has it
    /// (some writers qualify dependencies differently from the fields that use them).
    fn find(&self, full: &str, short: &str) -> Option<usize> {
        if let Some(&index) = self.full.get(full) {
            return Some(index);
        }
        let short = short.rsplit('/').next().unwrap_or(short);
        self.short.get(short).copied().flatten()
    }
}

/// `Header` → `std_msgs/Header` (ROS 1's special case); `Point` inside `geometry_msgs/Pose` →
/// `geometry_msgs/Point`; qualified names are normalised.
fn qualify(type_name: &str, owner: &str) -> String {
    if type_name.contains('/') {
        return normalise_type_name(type_name);
    }
    if type_name == "Header" {
        return "std_msgs/Header".to_owned();
    }
    match owner.split_once('/') {
        Some((package, _)) => format!("{package}/{type_name}"),
        None => type_name.to_owned(),
    }
}

/// Returns the definitions by name (for tests).
#[cfg(test)]
pub fn by_name(set: &MessageSet) -> std::collections::HashMap<&str, &MessageDef> {
    set.defs
        .iter()
        .map(|def| (def.name.as_str(), def))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const JOINT_STATE: &str = "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n\n================================================================================\nMSG: std_msgs/Header\n# comment\nbuiltin_interfaces/Time stamp\nstring frame_id\n\n================================================================================\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";

    #[test]
    fn parses_ros2_joint_state_with_dependencies() {
        let set = parse("sensor_msgs/msg/JointState", JOINT_STATE).unwrap();
        let root = &set.defs[set.root];
        assert_eq!(root.name, "sensor_msgs/JointState");
        assert_eq!(root.fields.len(), 5);
        assert_eq!(root.fields[1].arity, Arity::Sequence);
        let BaseType::Message(header) = root.fields[0].base else {
            panic!("header is not a message")
        };
        assert_eq!(set.defs[header].name, "std_msgs/Header");
        assert_eq!(by_name(&set)["builtin_interfaces/Time"].fields.len(), 2);
    }

    #[test]
    fn constants_defaults_bounds_and_comments() {
        let text = "int32 A=1\nint8 B = 2\nstring S=\"x # y\"\nint32 x 5 # default\nstring<=10 bounded\nint32[<=3] up_to_three\nfloat64[9] k #comment\nuint8 flag#trailing\n";
        let set = parse("pkg/msg/T", text).unwrap();
        let fields = &set.defs[0].fields;
        let names: Vec<&str> = fields.iter().map(|field| field.name.as_str()).collect();
        assert_eq!(names, ["x", "bounded", "up_to_three", "k", "flag"]);
        assert_eq!(fields[1].base, BaseType::Primitive(Primitive::String));
        assert_eq!(fields[2].arity, Arity::Sequence);
        assert_eq!(fields[3].arity, Arity::Fixed(9));
    }

    #[test]
    fn ros1_header_and_same_package_types_resolve() {
        let text = "Header header\nPose pose\n================================================================================\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n================================================================================\nMSG: geometry_msgs/Pose\nPoint position\n================================================================================\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n";
        let set = parse("geometry_msgs/PoseStamped", text).unwrap();
        assert_eq!(set.defs.len(), 4);
    }

    #[test]
    fn missing_types_and_bad_lines_are_errors() {
        assert!(matches!(
            parse("a/B", "Unknown thing\n"),
            Err(DefinitionError::MissingType { .. })
        ));
        assert!(matches!(
            parse("a/B", "int32\n"),
            Err(DefinitionError::BadLine { .. })
        ));
        assert!(matches!(
            parse("a/B", "int32[x] y\n"),
            Err(DefinitionError::BadArray { .. })
        ));
        // Time is filled in when a writer leaves it out.
        let set = parse("a/B", "builtin_interfaces/Time t\n").unwrap();
        assert_eq!(set.defs.len(), 2);
    }

    #[test]
    fn a_hundred_thousand_sections_resolve_in_linear_time() {
        // From fuzzing: resolving scanned every section per field (40 s for 100k sections).
        // Each section uses the next one, so every lookup is a hit.
        use std::fmt::Write as _;
        let count = 100_000;
        let mut text = String::from("T0 next\n");
        for index in 0..count {
            write!(text, "===\nMSG: p/T{index}\nT{} next\nint32 x\n", index + 1).unwrap();
        }
        write!(text, "===\nMSG: p/T{count}\nint32 x\n").unwrap();
        let set = parse("p/Root", &text).unwrap();
        assert_eq!(set.defs.len(), count + 2);
    }
}
