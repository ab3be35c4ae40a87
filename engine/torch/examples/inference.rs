//! Inference of both bundled networks on a whole recording, pure Rust (the engine's, as every
//! driftlab process runs it) against libtorch (in this process, no helper start-up), same run:
//!
//! ```sh
//! cargo run --release -p driftlab-torch --example inference [-- SEQUENCE_FOLDER [REPEAT]]
//! ```
//! (default: `../shared/euroc/V1_01_easy` with `assets/calib`, else a synthetic flight of the same
//! length with `assets/calib/synthetic`).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use driftlab_engine::calib::weights::META_FILE;
use driftlab_engine::calib::{imu_rows, Calibrators};
use driftlab_engine::dataset::synthetic::{generate, SyntheticConfig};
use driftlab_engine::dataset::{load_sequence, LoadOptions};
use driftlab_engine::Prepared;
use driftlab_torch::{rows_tensor, set_threads, weights};

fn main() -> driftlab_engine::Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut args = std::env::args().skip(1);
    let folder = args.next().map_or_else(|| root.join("../shared/euroc/V1_01_easy"), PathBuf::from);
    let repeat: usize = args.next().and_then(|r| r.parse().ok()).unwrap_or(5);
    let (seq, nets) = if folder.join("mav0/imu0/data.csv").is_file() {
        (load_sequence(&folder, &LoadOptions::default())?, root.join("assets/calib"))
    } else {
        eprintln!("{} has no IMU data: a synthetic flight of EuRoC length instead", folder.display());
        (generate(&SyntheticConfig { duration_s: 145.6, ..SyntheticConfig::adis16448(1) }), root.join("assets/calib/synthetic"))
    };
    let p = Prepared::new(&seq)?;
    let n = p.aligned.len();
    let best = |f: &mut dyn FnMut()| {
        let mut best = Duration::MAX;
        for _ in 0..repeat.max(1) {
            let start = Instant::now();
            f();
            best = best.min(start.elapsed());
        }
        best.as_secs_f64() * 1e3
    };
    let rust = Calibrators::load(&nets)?;
    let rust_ms = best(&mut || {
        let out = rust.calibrate(&p.aligned.gyro_raw, &p.aligned.acc_raw).expect("calibrates");
        std::hint::black_box(out);
    });
    println!("{} ({n} samples), both networks, fastest of {repeat}:", seq.name);
    println!("  pure Rust (driftlab-engine, all cores): {rust_ms:.1} ms");
    // libtorch as the helper runs them: gyroscope, then accelerometer on its output.
    let gyro = weights::load_dir(&nets.join("gyro"))?;
    let acc = weights::load_dir(&nets.join("acc"))?;
    assert!(nets.join("acc").join(META_FILE).is_file());
    let rows: Vec<[f32; 6]> = imu_rows(&p.aligned.acc_raw, &p.aligned.gyro_raw);
    let x = rows_tensor(&rows);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    for t in [1, threads] {
        set_threads(t);
        let ms = best(&mut || {
            tch::no_grad(|| {
                let w = gyro.net.forward_t(&x, false);
                let xa = tch::Tensor::cat(&[x.narrow(2, 0, 3), w], 2);
                drop(std::hint::black_box(acc.net.forward_t(&xa, false)));
            });
        });
        println!(
            "  libtorch 2.13 (in process, {t} thread{}): {ms:.1} ms; pure Rust takes {:.2}× its time",
            if t == 1 { "" } else { "s" },
            rust_ms / ms
        );
        if t == threads {
            break;
        }
    }
    Ok(())
}
