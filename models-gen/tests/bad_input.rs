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
