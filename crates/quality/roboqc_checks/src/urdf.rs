//! Joint limits from a URDF file: `<joint name=…><limit lower=… upper=… velocity=… effort=…/>`.
//!
//! Only the limits are read; no URDF crate is needed for that (the available ones pull in a
//! full kinematics stack), and roxmltree parses the XML.

use roboqc_model::{JointLimits, parse_urdf_limits};
use std::path::{Path, PathBuf};

/// A URDF that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum UrdfError {
    /// The file cannot be read.
    #[error("cannot read the URDF {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The XML is malformed.
    #[error("the URDF {} is not valid XML: {source}", path.display())]
    Xml {
        /// The file.
        path: PathBuf,
        /// Why.
        source: roxmltree::Error,
    },
}

/// The position, velocity and effort limits of every joint of the URDF at `path`
/// ([`roboqc_model::parse_urdf_limits`]).
pub fn joint_limits(path: &Path) -> Result<JointLimits, UrdfError> {
    let text = std::fs::read_to_string(path).map_err(|source| UrdfError::Read {
        path: path.to_owned(),
        source,
    })?;
    parse_urdf_limits(&text).map_err(|source| UrdfError::Xml {
        path: path.to_owned(),
        source,
    })
}
