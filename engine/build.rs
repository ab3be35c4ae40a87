//! Links libtorch with an rpath (torch-sys sets none, and cargo overwrites `LD_LIBRARY_PATH`),
//! and says whether the pretrained calibrators in `assets/calib/` can be bundled.

use std::path::{Path, PathBuf};

fn main() {
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    println!("cargo:rustc-check-cfg=cfg(driftlab_pretrained)");
    println!("cargo:rustc-check-cfg=cfg(driftlab_pretrained_synthetic)");
    let wasm = std::env::var("CARGO_CFG_TARGET_ARCH").is_ok_and(|a| a == "wasm32");
    if wasm || std::env::var_os("CARGO_FEATURE_TORCH").is_none() {
        return;
    }
    if let Some(dir) = std::env::var_os("LIBTORCH") {
        let dir = PathBuf::from(dir);
        let dir = if dir.is_absolute() { dir } else { std::env::current_dir().map(|d| d.join(&dir)).unwrap_or(dir) };
        println!("cargo:rustc-link-arg=-Wl,-rpath,{}", dir.join("lib").display());
    }
    // The networks for recordings (EuRoC's ADIS16448), and those for the synthetic flights.
    for (folder, cfg) in [("../assets/calib", "driftlab_pretrained"), ("../assets/calib/synthetic", "driftlab_pretrained_synthetic")] {
        let assets = Path::new(folder);
        let files = ["gyro/model.json", "gyro/weights.safetensors", "acc/model.json", "acc/weights.safetensors"];
        for f in files {
            println!("cargo:rerun-if-changed={}", assets.join(f).display());
        }
        if files.iter().all(|f| assets.join(f).is_file()) {
            println!("cargo:rustc-cfg={cfg}");
        }
    }
}
