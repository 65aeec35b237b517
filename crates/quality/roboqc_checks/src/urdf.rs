//! Joint limits from a URDF: `<joint name=…><limit lower=… upper=…/></joint>`.
//!
//! Only the limits are read; no URDF crate is needed for that (the available ones pull in a
//! full kinematics stack), and roxmltree parses the XML.

use std::collections::BTreeMap;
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

/// Joint name → `(lower, upper)` for every joint with a `<limit>` that has both bounds and is
/// not `continuous` (continuous joints have no position limit).
pub fn joint_limits(path: &Path) -> Result<BTreeMap<String, (f64, f64)>, UrdfError> {
    let text = std::fs::read_to_string(path).map_err(|source| UrdfError::Read {
        path: path.to_owned(),
        source,
    })?;
    parse_joint_limits(&text).map_err(|source| UrdfError::Xml {
        path: path.to_owned(),
        source,
    })
}

/// As [`joint_limits`], from XML text (the parser lives in the model, so that readers can
/// also take limits from a URDF a dataset carries, e.g. a ROS bag's `/robot_description`).
pub use roboqc_model::parse_joint_limits;
