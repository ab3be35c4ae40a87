//! End-to-end smoke test of the real binary: under Xvfb (software rendering through the Vulkan
//! driver lavapipe), `driftlab open V1_01_easy` opens its window, loads the recording, and a
//! screenshot of the screen shows the app drawn (not a blank or black screen).
//!
//! Needs `xvfb-run`, `xdotool` and ImageMagick's `import`, the binary built beside this test
//! (`cargo build -p driftlab`), and the real recordings; each absence is a printed SKIPPED.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::Duration;

fn tool(name: &str) -> bool {
    Command::new("sh").arg("-c").arg(format!("command -v {name}")).stdout(Stdio::null()).status().is_ok_and(|s| s.success())
}

/// The `driftlab` binary of the same build as this test (target/<profile>/driftlab).
fn binary() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let bin = exe.parent()?.parent()?.join("driftlab");
    bin.is_file().then_some(bin)
}

#[test]
fn window_opens_a_recording_and_draws_it() {
    let Some(sequence) = driftlab_tests::euroc_sequence("V1_01_easy") else { return };
    for t in ["xvfb-run", "xdotool", "import"] {
        if !tool(t) {
            eprintln!("SKIPPED: {t} not installed");
            return;
        }
    }
    let Some(bin) = binary() else {
        eprintln!("SKIPPED: the driftlab binary is not built beside this test (cargo build -p driftlab)");
        return;
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let shot = dir.path().join("window.png");
    let runtime = dir.path().join("xdg");
    std::fs::create_dir_all(&runtime).expect("runtime dir");
    let config = dir.path().join("config");
    // Start the window, wait until it has loaded and drawn, take a screenshot of the screen.
    let script = format!(
        r#"set -e
"{bin}" open "{seq}" > "{log}" 2>&1 &
APP=$!
for i in $(seq 1 120); do
  if xdotool search --name "driftlab" >/dev/null 2>&1; then break; fi
  sleep 0.5
done
xdotool search --name "driftlab" >/dev/null
sleep 25
kill -0 $APP
import -window root "{shot}"
kill $APP
wait $APP || true
"#,
        bin = bin.display(),
        seq = sequence.display(),
        log = dir.path().join("app.log").display(),
        shot = shot.display(),
    );
    let run = || {
        Command::new("xvfb-run")
            .args(["-a", "-s", "-screen 0 1440x900x24", "bash", "-c", &script])
            .env("XDG_RUNTIME_DIR", &runtime)
            .env("XDG_CONFIG_HOME", &config)
            .env("XDG_DATA_HOME", &config)
            .env("WGPU_BACKEND", "vulkan")
            .status()
            .expect("xvfb-run")
    };
    let mut status = run();
    let mut log = std::fs::read_to_string(dir.path().join("app.log")).unwrap_or_default();
    // An X server that xvfb-run started but the window could not reach (a busy machine, a
    // display number taken meanwhile) is the harness's failure, not the app's: once more.
    if !status.success() && log.contains("Failed to open connection to X server") {
        eprintln!("the X server was not reachable; starting it again");
        status = run();
        log = std::fs::read_to_string(dir.path().join("app.log")).unwrap_or_default();
    }
    assert!(status.success(), "the window did not open, load and stay up; its log:\n{log}");
    let png = std::fs::read(&shot).expect("screenshot written");
    assert!(png.len() > 20_000, "screenshot of {} bytes: blank screen?\n{log}", png.len());
    if let Ok(keep) = std::env::var("DRIFTLAB_KEEP_SCREENSHOT") {
        std::fs::copy(&shot, keep).expect("keep screenshot");
    }
    let _ = Duration::from_secs(0);
}
