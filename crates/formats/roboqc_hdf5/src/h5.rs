//! Thin, non-panicking helpers over `hdf5-metno`: listing members, reading attributes as text
//! and datasets as `f64`.

use hdf5::types::{FixedAscii, FixedUnicode, TypeDescriptor, VarLenAscii, VarLenUnicode};
use hdf5::{Dataset, Group, Location, LocationType};

/// Attribute text longer than this is left out of the metadata (robosuite stores whole MJCF
/// models and teleop configs as attributes; they are not metadata a check can use).
pub const MAX_ATTR_TEXT: usize = 512;

/// Why a dataset could not become numbers.
#[derive(Debug)]
pub enum NumericFail {
    /// Its element type has no numeric meaning (strings, compounds, enums other than bool).
    WrongType(String),
    /// The library failed to read it (corrupt chunk, truncated file).
    Unreadable(String),
}

/// Members of a group that are datasets and groups, each sorted by name.
pub fn members(group: &Group) -> (Vec<String>, Vec<String>) {
    let mut datasets = Vec::new();
    let mut groups = Vec::new();
    for name in group.member_names().unwrap_or_default() {
        match group.loc_type_by_name(&name) {
            Ok(LocationType::Dataset) => datasets.push(name),
            Ok(LocationType::Group) => groups.push(name),
            _ => {}
        }
    }
    datasets.sort();
    groups.sort();
    (datasets, groups)
}

/// Every dataset under `group`, recursively, as paths relative to it (`obs/eef_pos`).
/// `skip` names first-level groups not to descend into.
pub fn datasets_recursive(group: &Group, skip: &[&str]) -> Vec<String> {
    let mut out = Vec::new();
    collect(group, "", skip, &mut out, 0);
    out
}

fn collect(group: &Group, prefix: &str, skip: &[&str], out: &mut Vec<String>, depth: usize) {
    // A cap on depth keeps a pathological (or cyclic, through hard links) file from recursing
    // without end.
    if depth > 16 {
        return;
    }
    let (datasets, groups) = members(group);
    out.extend(datasets.into_iter().map(|name| format!("{prefix}{name}")));
    for name in groups {
        if depth == 0 && skip.contains(&name.as_str()) {
            continue;
        }
        if let Ok(child) = group.group(&name) {
            collect(&child, &format!("{prefix}{name}/"), skip, out, depth + 1);
        }
    }
}

/// Every dataset under `group`, recursively, opened, with its path relative to `group`;
/// `skip` names first-level groups not to descend into. Each member is opened as a dataset
/// first and as a group only when that fails, instead of asking its type first
/// (`H5Oget_info_by_name`, 12 % of a profile of reading robomimic demos) and opening it again
/// for each later look-up.
pub fn datasets_opened(group: &Group, skip: &[&str]) -> Vec<(String, Dataset)> {
    let mut out = Vec::new();
    collect_opened(group, "", skip, &mut out, 0);
    out
}

fn collect_opened(
    group: &Group,
    prefix: &str,
    skip: &[&str],
    out: &mut Vec<(String, Dataset)>,
    depth: usize,
) {
    if depth > 16 {
        return;
    }
    let mut names = group.member_names().unwrap_or_default();
    names.sort();
    let mut groups = Vec::new();
    for name in names {
        if depth == 0 && skip.contains(&name.as_str()) {
            continue;
        }
        match group.dataset(&name) {
            Ok(dataset) => out.push((format!("{prefix}{name}"), dataset)),
            Err(_) => groups.push(name),
        }
    }
    for name in groups {
        if let Ok(child) = group.group(&name) {
            collect_opened(&child, &format!("{prefix}{name}/"), skip, out, depth + 1);
        }
    }
}

/// The dataset at `path` under `group`, if there is one. One `H5Dopen`, which fails (quietly:
/// `hdf5-metno` silences the library's error stack) on a missing link, a missing intermediate
/// group or a group; checking each link and the object type first cost two more library calls
/// per dataset.
pub fn dataset(group: &Group, path: &str) -> Option<Dataset> {
    if path.split('/').all(str::is_empty) {
        return None;
    }
    group.dataset(path).ok()
}

/// The shape of a dataset (`[]` for a scalar; empty as well when the library fails).
pub fn shape(dataset: &Dataset) -> Vec<usize> {
    dataset.get_shape().unwrap_or_default()
}

/// Whether the dataset's elements are unsigned bytes.
pub fn is_uint8(dataset: &Dataset) -> bool {
    matches!(
        dataset.dtype().and_then(|dtype| dtype.to_descriptor()),
        Ok(TypeDescriptor::Unsigned(hdf5::types::IntSize::U1))
    )
}

/// The element type in numpy's words, for messages and frame encodings.
pub fn dtype_name(dataset: &Dataset) -> String {
    match dataset.dtype().and_then(|dtype| dtype.to_descriptor()) {
        Ok(TypeDescriptor::Integer(size)) => format!("int{}", size as usize * 8),
        Ok(TypeDescriptor::Unsigned(size)) => format!("uint{}", size as usize * 8),
        Ok(TypeDescriptor::Float(size)) => format!("float{}", size as usize * 8),
        Ok(TypeDescriptor::Boolean) => "bool".to_owned(),
        Ok(TypeDescriptor::Enum(_)) => "enum".to_owned(),
        Ok(TypeDescriptor::Compound(_)) => "compound".to_owned(),
        Ok(
            TypeDescriptor::FixedAscii(_)
            | TypeDescriptor::FixedUnicode(_)
            | TypeDescriptor::VarLenAscii
            | TypeDescriptor::VarLenUnicode,
        ) => "string".to_owned(),
        Ok(other) => format!("{other}"),
        Err(error) => format!("unknown ({error})"),
    }
}

/// Reads a whole dataset as `f64`, converting every integer, float and bool type.
pub fn read_f64(dataset: &Dataset) -> Result<Vec<f64>, NumericFail> {
    let descriptor = dataset
        .dtype()
        .and_then(|dtype| dtype.to_descriptor())
        .map_err(|error| NumericFail::Unreadable(error.to_string()))?;
    let unreadable = |error: hdf5::Error| NumericFail::Unreadable(error.to_string());
    // Each number type is read as itself and widened here: asking HDF5 for doubles makes it
    // convert, and every converting read allocates and zeroes a 1 MB conversion buffer (a
    // twentieth of reading a robomimic demo, whose `dones` are int64). Sizes compare as
    // numbers so that an `f16` feature of the binding cannot make the match non-exhaustive;
    // any other width is left to HDF5's conversion.
    match descriptor {
        TypeDescriptor::Integer(size) => match size as usize {
            1 => widened::<i8>(dataset, f64::from),
            2 => widened::<i16>(dataset, f64::from),
            4 => widened::<i32>(dataset, f64::from),
            8 => widened::<i64>(dataset, |value| value as f64),
            _ => dataset.read_raw::<f64>(),
        }
        .map_err(unreadable),
        TypeDescriptor::Unsigned(size) => match size as usize {
            1 => widened::<u8>(dataset, f64::from),
            2 => widened::<u16>(dataset, f64::from),
            4 => widened::<u32>(dataset, f64::from),
            8 => widened::<u64>(dataset, |value| value as f64),
            _ => dataset.read_raw::<f64>(),
        }
        .map_err(unreadable),
        TypeDescriptor::Float(size) => match size as usize {
            4 => widened::<f32>(dataset, f64::from),
            _ => dataset.read_raw::<f64>(),
        }
        .map_err(unreadable),
        // h5py stores numpy bools as an int8 enum {FALSE, TRUE}; hdf5-metno maps that to bool.
        TypeDescriptor::Boolean => dataset
            .read_raw::<bool>()
            .map(|values| values.into_iter().map(f64::from).collect())
            .map_err(unreadable),
        other => Err(NumericFail::WrongType(format!(
            "elements of type {} have no numeric value",
            type_words(&other)
        ))),
    }
}

/// A dataset of `T` read as stored and widened to `f64` here.
fn widened<T: hdf5::H5Type + Copy>(
    dataset: &Dataset,
    widen: fn(T) -> f64,
) -> hdf5::Result<Vec<f64>> {
    Ok(dataset.read_raw::<T>()?.into_iter().map(widen).collect())
}

fn type_words(descriptor: &TypeDescriptor) -> String {
    match descriptor {
        TypeDescriptor::Enum(_) => "enum (other than h5py's bool)".to_owned(),
        TypeDescriptor::FixedAscii(_)
        | TypeDescriptor::FixedUnicode(_)
        | TypeDescriptor::VarLenAscii
        | TypeDescriptor::VarLenUnicode => "string".to_owned(),
        other => other.to_string(),
    }
}

/// Reads a 1-D dataset of strings (robomimic's `mask/<key>` lists of demo names).
pub fn read_strings(dataset: &Dataset) -> Option<Vec<String>> {
    let descriptor = dataset
        .dtype()
        .and_then(|dtype| dtype.to_descriptor())
        .ok()?;
    let trim = |text: &str| text.trim_end_matches('\0').trim().to_owned();
    match descriptor {
        TypeDescriptor::FixedAscii(_) => dataset
            .read_raw::<FixedAscii<256>>()
            .ok()
            .map(|values| values.iter().map(|v| trim(v.as_str())).collect()),
        TypeDescriptor::FixedUnicode(_) => dataset
            .read_raw::<FixedUnicode<256>>()
            .ok()
            .map(|values| values.iter().map(|v| trim(v.as_str())).collect()),
        TypeDescriptor::VarLenAscii => dataset
            .read_raw::<VarLenAscii>()
            .ok()
            .map(|values| values.iter().map(|v| trim(v.as_str())).collect()),
        TypeDescriptor::VarLenUnicode => dataset
            .read_raw::<VarLenUnicode>()
            .ok()
            .map(|values| values.iter().map(|v| trim(v.as_str())).collect()),
        _ => None,
    }
}

/// Every scalar attribute of an object as text, sorted by name. Array attributes are skipped.
pub fn scalar_attrs(location: &Location) -> Vec<(String, String)> {
    let mut names = location.attr_names().unwrap_or_default();
    names.sort();
    names
        .into_iter()
        .filter_map(|name| attr_text(location, &name).map(|text| (name, text)))
        .collect()
}

/// One scalar attribute as text (numbers without a trailing `.0` when whole, bools as
/// `true`/`false`), or `None` when missing, not scalar or of another type.
pub fn attr_text(location: &Location, name: &str) -> Option<String> {
    let attr = location.attr(name).ok()?;
    if !attr.get_shape().ok()?.is_empty() {
        return None;
    }
    let descriptor = attr.dtype().and_then(|dtype| dtype.to_descriptor()).ok()?;
    match descriptor {
        TypeDescriptor::Integer(_) => attr.read_scalar::<i64>().ok().map(|v| v.to_string()),
        TypeDescriptor::Unsigned(_) => attr.read_scalar::<u64>().ok().map(|v| v.to_string()),
        TypeDescriptor::Float(_) => attr.read_scalar::<f64>().ok().map(|v| v.to_string()),
        TypeDescriptor::Boolean => attr.read_scalar::<bool>().ok().map(|v| v.to_string()),
        TypeDescriptor::VarLenUnicode => attr
            .read_scalar::<VarLenUnicode>()
            .ok()
            .map(|v| v.as_str().to_owned()),
        TypeDescriptor::VarLenAscii => attr
            .read_scalar::<VarLenAscii>()
            .ok()
            .map(|v| v.as_str().to_owned()),
        TypeDescriptor::FixedAscii(_) => attr
            .read_scalar::<FixedAscii<4096>>()
            .ok()
            .map(|v| v.as_str().trim_end_matches('\0').to_owned()),
        TypeDescriptor::FixedUnicode(_) => attr
            .read_scalar::<FixedUnicode<4096>>()
            .ok()
            .map(|v| v.as_str().trim_end_matches('\0').to_owned()),
        _ => None,
    }
}
