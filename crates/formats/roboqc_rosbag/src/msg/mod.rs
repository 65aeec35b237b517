//! ROS messages without ROS: definitions, decoding, typed views.

pub mod builtin;
pub mod decode;
pub mod definition;
pub mod value;
pub mod views;

pub use decode::{DecodeError, Wire, decode};
pub use definition::{DefinitionError, MessageSet, normalise_type_name, parse};
pub use value::{Struct, Value};
pub use views::{Typed, view};
