//! Bad input is rejected with a message naming the element (and its line where known).

use hmpc_models_gen::{generate, GenError};

/// A valid two-link arm; each test breaks one thing.
const URDF: &str = r#"<?xml version="1.0"?>
<robot name="arm">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="l1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <link name="l1">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="j2" type="continuous">
    <parent link="l1"/>
    <child link="l2"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="l2">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
</robot>
"#;

const SIDE: &str = r#"
name = "arm"
type_name = "Arm"
doc = "A test arm."
urdf = "arm.urdf"
actuated = ["j1"]

[[loop]]
name = "pin"
frame = "base"
rows = ["x", "z"]
point_a = { link = "l2", xyz = [0.2, 0.0, 0.0] }
point_b = { link = "base", xyz = [0.3, 0.0, 0.0] }

[[task]]
name = "tip"
link = "l2"
xyz = [0.2, 0.0, 0.0]
"#;

fn run(urdf: &str, side: &str) -> Result<String, GenError> {
    generate(side, "arm.toml", urdf, "arm.urdf", "crate")
}

fn error(urdf: &str, side: &str) -> String {
    match run(urdf, side) {
        Ok(_) => panic!("bad input was accepted"),
        Err(e) => e.message,
    }
}

fn assert_mentions(message: &str, parts: &[&str]) {
    for p in parts {
        assert!(
            message.contains(p),
            "message {message:?} does not mention {p:?}"
        );
    }
}

#[test]
fn valid_input_generates_a_model() {
    let code = run(URDF, SIDE).expect("valid input");
    assert!(code.contains("impl RobotModel<2, 1, 2> for Arm"));
    assert!(code.contains("const JOINT_NAMES: [&'static str; 2] = [\"j1\", \"j2\"];"));
    assert!(code.contains("pub const TIP: usize = 0;"));
}

#[test]
fn unsupported_joint_type_is_rejected_with_name_and_line() {
    let urdf = URDF.replace(
        r#"<joint name="j2" type="continuous">"#,
        r#"<joint name="j2" type="floating">"#,
    );
    let m = error(&urdf, SIDE);
    assert_mentions(
        &m,
        &[
            "arm.urdf",
            "joint 'j2'",
            "line 18",
            "unsupported joint type",
            "Floating",
        ],
    );
}

#[test]
fn missing_link_is_rejected() {
    let urdf = URDF.replace(r#"<child link="l2"/>"#, r#"<child link="ghost"/>"#);
    let m = error(&urdf, SIDE);
    assert_mentions(
        &m,
        &["joint 'j2'", "line 18", "child link 'ghost' is not defined"],
    );
}

#[test]
fn loop_naming_an_unknown_frame_is_rejected() {
    let side = SIDE.replace(r#"frame = "base""#, r#"frame = "nowhere""#);
    let m = error(URDF, &side);
    assert_mentions(
        &m,
        &["arm.toml", "loop 'pin'", "frame 'nowhere'", "line 10"],
    );
    let side = SIDE.replace(r#"point_a = { link = "l2""#, r#"point_a = { link = "l9""#);
    let m = error(URDF, &side);
    assert_mentions(
        &m,
        &[
            "loop 'pin' point_a",
            "link 'l9' is not in the URDF",
            "line 12",
        ],
    );
}

#[test]
fn second_root_is_rejected() {
    let urdf = URDF.replace("</robot>", "  <link name=\"stray\"/>\n</robot>");
    let m = error(&urdf, SIDE);
    assert_mentions(
        &m,
        &["second root", "'base'", "'stray'", "line 3", "line 31"],
    );
}

#[test]
fn non_finite_numbers_are_rejected() {
    let urdf = URDF.replacen(r#"<mass value="1.0"/>"#, r#"<mass value="nan"/>"#, 1);
    let m = error(&urdf, SIDE);
    assert_mentions(&m, &["link 'l1'", "line 11", "mass", "non-finite"]);

    let urdf = URDF.replace(
        r#"<origin xyz="0.2 0 0" rpy="0 0 0"/>"#,
        r#"<origin xyz="0.2 inf 0" rpy="0 0 0"/>"#,
    );
    let m = error(&urdf, SIDE);
    assert_mentions(&m, &["joint 'j2'", "origin xyz", "non-finite"]);

    let side = SIDE.replace("xyz = [0.2, 0.0, 0.0]\n", "xyz = [nan, 0.0, 0.0]\n");
    let m = error(URDF, &side);
    assert_mentions(&m, &["task 'tip'", "non-finite"]);
}

#[test]
fn other_side_file_mistakes_are_named() {
    let side = SIDE.replace(r#"actuated = ["j1"]"#, r#"actuated = ["j7"]"#);
    assert_mentions(
        &error(URDF, &side),
        &["actuated joint 'j7'", "not a moving joint"],
    );
    let side = SIDE.replace(r#"rows = ["x", "z"]"#, r#"rows = ["x", "w"]"#);
    assert_mentions(&error(URDF, &side), &["loop 'pin'", "row 'w'"]);
    let side = SIDE.replace("doc = ", "colour = \"red\"\ndoc = ");
    assert_mentions(&error(URDF, &side), &["arm.toml", "colour"]);
    let side = format!("{SIDE}\n[configurations.home]\ndoc = \"x\"\nq = {{ j1 = 0.0 }}\n");
    assert_mentions(
        &error(URDF, &side),
        &["configuration 'home'", "joint 'j2' has no value"],
    );
}

#[test]
fn impossible_inertias_are_rejected_with_link_and_line() {
    let inertia = r#"<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#;
    let cases = [
        (
            r#"<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="-0.01"/>"#,
            "not positive semi-definite",
        ),
        (
            r#"<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.03"/>"#,
            "triangle inequality",
        ),
        (
            r#"<inertia ixx="0.01" ixy="0.02" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#,
            "not positive semi-definite",
        ),
        (
            r#"<inertia ixx="1e200" ixy="0" ixz="0" iyy="1e200" iyz="0" izz="1e200"/>"#,
            "implausible",
        ),
    ];
    for (bad, why) in cases {
        let urdf = URDF.replacen(inertia, bad, 1);
        assert_mentions(
            &error(&urdf, SIDE),
            &["arm.urdf", "link 'l1'", "line 11", why],
        );
    }
    let urdf = URDF.replacen(r#"<mass value="1.0"/>"#, r#"<mass value="1e200"/>"#, 1);
    assert_mentions(
        &error(&urdf, SIDE),
        &["link 'l1'", "line 11", "mass", "implausible"],
    );
    let urdf = URDF.replacen(r#"<mass value="1.0"/>"#, r#"<mass value="-1.0"/>"#, 1);
    assert_mentions(
        &error(&urdf, SIDE),
        &["link 'l1'", "line 11", "negative mass"],
    );
}

#[test]
fn implausible_lengths_are_rejected_before_they_overflow() {
    let urdf = URDF.replace(
        r#"<origin xyz="0.2 0 0" rpy="0 0 0"/>"#,
        r#"<origin xyz="1e200 0 0" rpy="0 0 0"/>"#,
    );
    assert_mentions(
        &error(&urdf, SIDE),
        &["joint 'j2'", "line 18", "origin xyz", "implausible"],
    );
}

#[test]
fn a_robot_without_mass_is_rejected() {
    let massless = URDF
        .replace(r#"<mass value="1.0"/>"#, r#"<mass value="0.0"/>"#)
        .replace(
            r#"<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#,
            r#"<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>"#,
        );
    assert_mentions(&error(&massless, SIDE), &["arm.urdf", "no mass"]);
}

#[test]
fn a_joint_that_moves_nothing_makes_m_singular_and_is_named() {
    // l2 massless and without inertia: joint j2 carries nothing, so M is singular.
    let urdf = URDF.replacen(r#"<mass value="1.0"/>"#, r#"<mass value="0.0"/>"#, 2);
    let urdf = urdf.replacen(r#"<mass value="0.0"/>"#, r#"<mass value="1.0"/>"#, 1);
    let urdf = urdf.replacen(
        r#"<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#,
        "INERTIA",
        1,
    );
    let urdf = urdf
        .replacen(
            r#"<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#,
            r#"<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>"#,
            1,
        )
        .replace(
            "INERTIA",
            r#"<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#,
        );
    assert_mentions(
        &error(&urdf, SIDE),
        &[
            "joint 'j2'",
            "line 18",
            "mass matrix is singular",
            "link 'l2'",
        ],
    );
}

#[test]
fn malformed_xml_names_its_line() {
    let urdf = URDF.replace(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 1 0">"#);
    assert_mentions(
        &error(&urdf, SIDE),
        &["arm.urdf", "not well-formed XML", "at 10:3"],
    );
}

#[test]
fn prismatic_joints_generate() {
    let urdf = URDF.replace(
        r#"<joint name="j2" type="continuous">"#,
        r#"<joint name="j2" type="prismatic">"#,
    );
    let code = run(&urdf, SIDE).expect("prismatic joint");
    assert!(
        code.contains("| 1 | `j2` | prismatic | `l2` | no |"),
        "{code}"
    );
}

/// The two-link arm with a mimic: j2 follows j1.
fn with_mimic(mimic: &str) -> String {
    URDF.replace(
        r#"    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>"#,
        &format!(
            r#"    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    {mimic}
  </joint>"#
        ),
    )
}

#[test]
fn mimic_joints_become_constraint_rows() {
    let urdf = with_mimic(r#"<mimic joint="j1" multiplier="-2" offset="0.5"/>"#);
    let code = run(&urdf, SIDE).expect("mimic");
    // Two loop rows, then the mimic row.
    assert!(code.contains("impl RobotModel<2, 1, 3> for Arm"), "{code}");
    assert!(code.contains("pub const MIMIC_J2: usize = 2;"), "{code}");
    assert!(
        code.contains("residual[2] = q1 + q0.scale(2.0) - S::from_f64(0.5);"),
        "{code}"
    );
    assert!(
        code.contains("jacobian[(2, 0)] = S::from_f64(2.0);"),
        "{code}"
    );
    assert!(code.contains("jacobian[(2, 1)] = S::one();"), "{code}");
}

#[test]
fn mimics_that_cannot_hold_are_refused_by_name() {
    let urdf = with_mimic(r#"<mimic joint="ghost"/>"#);
    assert_mentions(
        &error(&urdf, SIDE),
        &["joint 'j2'", "line 18", "mimic of 'ghost'", "no joint"],
    );
    let urdf = with_mimic(r#"<mimic joint="j2"/>"#);
    assert_mentions(&error(&urdf, SIDE), &["joint 'j2'", "cannot mimic itself"]);
    let urdf = with_mimic(r#"<mimic joint="j1"/>"#);
    let side = SIDE.replace("[[loop]]", "[locked]\nj1 = 0.5\n\n[[loop]]");
    let side = side.replace(r#"actuated = ["j1"]"#, r#"actuated = ["j2"]"#);
    assert_mentions(
        &error(&urdf, &side),
        &["joint 'j2'", "mimic of 'j1'", "one of its joints is locked"],
    );
    let side = side.replace("j1 = 0.5\n", "j1 = 0.5\nj2 = 0.4\n");
    assert_mentions(&error(&urdf, &side), &["joint 'j2'", "break the mimic"]);
}

#[test]
fn locked_joints_are_checked() {
    let side = SIDE.replace("[[loop]]", "[locked]\nj1 = 2.0\n\n[[loop]]");
    assert_mentions(
        &error(URDF, &side),
        &["locked joint 'j1'", "line 4", "outside its limits [-1, 1]"],
    );
    let side = SIDE.replace("[[loop]]", "[locked]\nj9 = 0.0\n\n[[loop]]");
    assert_mentions(
        &error(URDF, &side),
        &["locked joint 'j9'", "not a moving joint"],
    );
    // A locked joint is not a joint of the model any more.
    let side = SIDE
        .replace("[[loop]]", "[locked]\nj1 = 0.5\n\n[[loop]]")
        .replace(r#"actuated = ["j1"]"#, r#"actuated = ["j2"]"#);
    let code = run(URDF, &side).expect("locked j1");
    assert!(code.contains("impl RobotModel<1, 1, 2> for Arm"), "{code}");
    let side =
        format!("{side}\n[configurations.home]\ndoc = \"x\"\nq = {{ j1 = 0.5, j2 = 0.0 }}\n");
    assert_mentions(
        &error(URDF, &side),
        &["configuration 'home'", "'j1'", "is locked"],
    );
}
