//! Says whether the pretrained calibrators in `assets/calib/` can be built into the binary.

use std::path::Path;

fn main() {
    println!("cargo:rustc-check-cfg=cfg(driftlab_pretrained)");
    println!("cargo:rustc-check-cfg=cfg(driftlab_pretrained_synthetic)");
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
