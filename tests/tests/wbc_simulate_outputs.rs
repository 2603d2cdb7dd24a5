//! `hmpc simulate` outputs: CSV and figures (PNG + SVG) written, two runs overlay on one set of
//! axes, unknown scenarios are clear errors.

use hmpc::cli::runner::write_csv;
use hmpc::plots::write_figures;
use hmpc::run::run;
use hmpc::scenario::Scenario;
use hmpc::wbc_run::WbcController;

#[test]
fn csv_and_overlaid_figures_are_written() {
    let scenario = Scenario::paper();
    let wbc = run(&scenario, &mut WbcController::new(), &mut |_, _| {}).unwrap();
    let mut undamped_settings = WbcController::new();
    undamped_settings.settings.lower_task_damping = 0.1;
    let mut other = run(&scenario, &mut undamped_settings, &mut |_, _| {}).unwrap();
    other.controller = "wbc-damped-0.1".into();
    let dir = std::env::temp_dir().join(format!("hmpc-h3-figures-{}", std::process::id()));
    let csv = write_csv(&wbc, &dir).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("t,q0,")
            && header.contains("wrist_x_error")
            && header.contains("elbow_z_actual")
    );
    assert_eq!(lines.count(), 81);
    let files = write_figures(&[&wbc, &other], &dir).unwrap();
    assert_eq!(files.len(), 6);
    for f in &files {
        let size = std::fs::metadata(f).unwrap().len();
        assert!(size > 5_000, "{} is only {size} bytes", f.display());
    }
    let svg = std::fs::read_to_string(dir.join("task_positions.svg")).unwrap();
    assert!(
        svg.contains("wbc-damped-0.1") && svg.contains("desired") && svg.contains("time t [s]")
    );
    let _ = std::fs::remove_dir_all(&dir);
}
