//! Joint limits from URDF text: `<joint name=…><limit lower=… upper=…/></joint>`.
//!
//! Parsing text is not I/O, so it lives in the model: the checks read a URDF file the user
//! names, readers hand over a URDF the dataset carries (a ROS bag's `/robot_description`).
//! Only the limits are read; no URDF crate is needed for that (the available ones pull in a
//! full kinematics stack), and roxmltree parses the XML.

use std::collections::BTreeMap;

/// Joint name → `(lower, upper)` for every joint with a `<limit>` that has both bounds and is
/// not `continuous` (continuous joints have no position limit).
pub fn parse_joint_limits(text: &str) -> Result<BTreeMap<String, (f64, f64)>, roxmltree::Error> {
    let document = roxmltree::Document::parse(text)?;
    let mut limits = BTreeMap::new();
    for joint in document
        .descendants()
        .filter(|node| node.has_tag_name("joint"))
    {
        let (Some(name), kind) = (joint.attribute("name"), joint.attribute("type")) else {
            continue;
        };
        if matches!(kind, Some("continuous" | "fixed" | "floating" | "planar")) {
            continue;
        }
        let Some(limit) = joint.children().find(|node| node.has_tag_name("limit")) else {
            continue;
        };
        let bound = |key| {
            limit
                .attribute(key)
                .and_then(|v: &str| v.trim().parse::<f64>().ok())
        };
        if let (Some(lower), Some(upper)) = (bound("lower"), bound("upper"))
            && lower < upper
        {
            limits.insert(name.to_owned(), (lower, upper));
        }
    }
    Ok(limits)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_revolute_and_prismatic_limits() {
        let urdf = r#"<robot name="r">
          <joint name="j1" type="revolute"><limit lower="-3.0" upper="3.0" effort="1" velocity="1"/></joint>
          <joint name="wheel" type="continuous"><limit effort="1" velocity="1"/></joint>
          <joint name="finger" type="prismatic"><limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
          <joint name="base" type="fixed"/>
        </robot>"#;
        let limits = parse_joint_limits(urdf).unwrap();
        assert_eq!(limits.len(), 2);
        assert_eq!(limits["j1"], (-3.0, 3.0));
        assert_eq!(limits["finger"], (0.0, 0.04));
        assert!(parse_joint_limits("<robot>").is_err());
    }
}
