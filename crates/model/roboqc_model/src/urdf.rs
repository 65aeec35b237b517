//! Joint limits from URDF text: `<joint name=…><limit lower=… upper=… velocity=… effort=…/>`.
//!
//! Parsing text is not I/O, so it lives in the model: the checks read a URDF file the user
//! names, readers hand over a URDF the dataset carries (a ROS bag's `/robot_description`).
//! Only the `<limit>` elements are read. The URDF crates on crates.io (`urdf-rs` and those built
//! on it) deserialise the whole robot, links, meshes and all, and reject files with elements
//! they do not model (Gazebo and transmission tags are common in real URDFs); roxmltree reads
//! the XML and these 40 lines read the four attributes.

use crate::kind::JointLimits;

/// The position, velocity and effort limits of every joint with a `<limit>`.
///
/// - position: `(lower, upper)` when both are given, `lower < upper`, and the joint is not
///   `continuous` (continuous joints have no position limit);
/// - velocity and effort: `(-v, v)` for a positive `velocity` / `effort` attribute, whatever
///   the joint type (a continuous wheel joint has them too).
pub fn parse_urdf_limits(text: &str) -> Result<JointLimits, roxmltree::Error> {
    let document = roxmltree::Document::parse(text)?;
    let mut limits = JointLimits::default();
    for joint in document
        .descendants()
        .filter(|node| node.has_tag_name("joint"))
    {
        let (Some(name), kind) = (joint.attribute("name"), joint.attribute("type")) else {
            continue;
        };
        if matches!(kind, Some("fixed" | "floating" | "planar")) {
            continue;
        }
        let Some(limit) = joint.children().find(|node| node.has_tag_name("limit")) else {
            continue;
        };
        let bound = |key| {
            limit
                .attribute(key)
                .and_then(|v: &str| v.trim().parse::<f64>().ok())
                .filter(|v| v.is_finite())
        };
        if kind != Some("continuous")
            && let (Some(lower), Some(upper)) = (bound("lower"), bound("upper"))
            && lower < upper
        {
            limits.position.insert(name.to_owned(), (lower, upper));
        }
        if let Some(velocity) = bound("velocity").filter(|v| *v > 0.0) {
            limits
                .velocity
                .insert(name.to_owned(), (-velocity, velocity));
        }
        if let Some(effort) = bound("effort").filter(|v| *v > 0.0) {
            limits.effort.insert(name.to_owned(), (-effort, effort));
        }
    }
    Ok(limits)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_position_velocity_and_effort_limits() {
        let urdf = r#"<robot name="r">
          <joint name="j1" type="revolute"><limit lower="-3.0" upper="3.0" effort="87" velocity="2.175"/></joint>
          <joint name="wheel" type="continuous"><limit effort="1" velocity="10"/></joint>
          <joint name="finger" type="prismatic"><limit lower="0" upper="0.04" effort="20" velocity="0.2"/></joint>
          <joint name="base" type="fixed"/>
          <joint name="bad" type="revolute"><limit lower="1" upper="-1" velocity="0"/></joint>
        </robot>"#;
        let limits = parse_urdf_limits(urdf).unwrap();
        assert_eq!(limits.position.len(), 2);
        assert_eq!(limits.position["j1"], (-3.0, 3.0));
        assert_eq!(limits.position["finger"], (0.0, 0.04));
        assert_eq!(limits.velocity["j1"], (-2.175, 2.175));
        assert_eq!(limits.velocity["wheel"], (-10.0, 10.0));
        assert_eq!(limits.effort["finger"], (-20.0, 20.0));
        assert!(!limits.position.contains_key("wheel"));
        assert!(!limits.velocity.contains_key("bad"));
        assert!(parse_urdf_limits("<robot>").is_err());
    }
}
