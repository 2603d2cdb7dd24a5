//! The generator's numbers, evaluated at generation time (`hmpc_models_gen::numeric`, the same
//! folded constants the emitted code carries): a massless link keeps its rotational inertia,
//! and a robot scaled to 1/100 of its size gives the unscaled robot's dynamics after
//! rescaling, so no small constant is rounded away.

use hmpc_models_gen::numeric::{bias, mass_matrix};
use hmpc_models_gen::tree::{self, Tree};
use hmpc_models_gen::Builder;
use std::collections::BTreeMap;

const PANDA: &str = include_str!("../../models/panda/panda.urdf");

fn parse(urdf: &str, locked: &[(&str, f64)]) -> Tree {
    let locked: BTreeMap<String, f64> = locked.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    tree::parse(urdf, "test.urdf", &locked).expect("valid URDF")
}

fn one_joint(link_inertial: &str, extra: &str) -> String {
    format!(
        r#"<robot name="r">
  <link name="base"/>
  <joint name="j" type="continuous">
    <parent link="base"/><child link="wheel"/><axis xyz="0 0 1"/>
  </joint>
  <link name="wheel">{link_inertial}</link>
  {extra}
</robot>"#
    )
}

#[test]
fn a_massless_link_keeps_its_rotational_inertia() {
    let flywheel = r#"<inertial><mass value="0"/>
        <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.1"/></inertial>"#;
    let m = mass_matrix(&parse(&one_joint(flywheel, ""), &[]), &[0.3]);
    assert_eq!(m, vec![vec![0.1]]);

    // Merged through a fixed joint into a massive link, off the axis: both inertias count,
    // the massless piece without a parallel-axis term.
    let rim = r#"<joint name="fix" type="fixed"><parent link="wheel"/><child link="hub"/>
        <origin xyz="0.2 0 0" rpy="0 0 0"/></joint>
      <link name="hub"><inertial><mass value="0"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.02"/></inertial></link>"#;
    let massive = r#"<inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="2"/>
        <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.1"/></inertial>"#;
    let m = mass_matrix(&parse(&one_joint(massive, rim), &[]), &[0.0]);
    let want = 0.1 + 2.0 * 0.1 * 0.1 + 0.02;
    assert!((m[0][0] - want).abs() < 1e-15, "{m:?} vs {want}");
}

/// `text` with every number of each `<tag attr="…">` multiplied by `factor`.
fn scale_attribute(text: &str, opening: &str, factor: f64) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(at) = rest.find(opening) {
        let (head, tail) = rest.split_at(at + opening.len());
        out.push_str(head);
        let end = tail.find('"').expect("closing quote");
        let scaled: Vec<String> = tail[..end]
            .split_whitespace()
            .map(|v| format!("{:?}", v.parse::<f64>().expect("number") * factor))
            .collect();
        out.push_str(&scaled.join(" "));
        rest = &tail[end..];
    }
    out.push_str(rest);
    out
}

#[test]
fn a_panda_scaled_to_a_hundredth_matches_the_panda_after_rescaling() {
    let s: f64 = 0.01;
    let mut small = scale_attribute(PANDA, r#"<origin xyz=""#, s);
    small = scale_attribute(&small, r#"<mass value=""#, s.powi(3));
    for entry in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"] {
        small = scale_attribute(&small, &format!(r#" {entry}=""#), s.powi(5));
    }
    assert_ne!(small, PANDA);
    let fingers = |v: f64| [("panda_finger_joint1", v), ("panda_finger_joint2", v)];
    let big = parse(PANDA, &fingers(0.04));
    let small = parse(&small, &fingers(0.04 * s));
    let mut worst = [0.0f64; 3];
    for k in 0..6 {
        let q: Vec<f64> = (0..7)
            .map(|j| (0.7 * (k * 7 + j) as f64).sin() * 1.5)
            .collect();
        let qd: Vec<f64> = (0..7).map(|j| (1.1 * (k * 7 + j) as f64).cos()).collect();
        let rel = |a: &[f64], b: &[f64], scale: f64| {
            let size = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            a.iter()
                .zip(b)
                .fold(0.0f64, |m, (x, y)| m.max((x / scale - y).abs()))
                / size
        };
        // M scales as mass × length² = s⁵, the velocity terms of b likewise, gravity's as s⁴.
        let (mb, ms) = (mass_matrix(&big, &q), mass_matrix(&small, &q));
        worst[0] = worst[0].max(rel(&ms.concat(), &mb.concat(), s.powi(5)));
        let zero = vec![0.0; 7];
        worst[1] = worst[1].max(rel(
            &bias(&small, &q, &qd, 0.0),
            &bias(&big, &q, &qd, 0.0),
            s.powi(5),
        ));
        worst[2] = worst[2].max(rel(
            &bias(&small, &q, &zero, 9.81),
            &bias(&big, &q, &zero, 9.81),
            s.powi(4),
        ));
    }
    println!(
        "Panda at 1/100, rescaled vs unscaled: M {:.1e}, velocity terms {:.1e}, gravity {:.1e}",
        worst[0], worst[1], worst[2]
    );
    assert!(worst.iter().all(|w| *w < 1e-12), "{worst:?}");
}

#[test]
fn builder_writes_an_includable_module_named_after_the_robot() {
    let dir = std::env::temp_dir().join(format!("hmpc-builder-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let side = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/panda/panda.toml");
    let path = Builder::new(side)
        .out_dir(&dir)
        .generate()
        .expect("generates");
    assert_eq!(path, dir.join("panda.rs"));
    let text = std::fs::read_to_string(&path).unwrap();
    // include! refuses inner attributes and inner docs.
    assert!(!text.contains("#!["), "inner attribute in an included file");
    assert!(!text.contains("//!"), "inner doc in an included file");
    assert!(text.contains("use hmpc_core::model::"));
    assert!(text.contains("impl RobotModel<7, 7, 0> for Panda"));
    std::fs::remove_dir_all(&dir).unwrap();
    // Outside a build script and without out_dir, the error says what to do.
    let e = Builder::new(side).generate().unwrap_err();
    assert!(e.message.contains("OUT_DIR"), "{e}");
}
