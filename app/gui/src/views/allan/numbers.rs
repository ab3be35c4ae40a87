//! The numbers: the fitted N, K and B per axis and variant beside the reference's, as the table
//! beside the plots and as the CSV behind the figure.

use std::fmt::Write as _;

use driftlab_engine::allan::{self, AllanReport, AllanSignal};
use driftlab_engine::{Sensor, Variant};
use egui::{RichText, Ui};

use super::super::{number, variant_label, AXES};
use super::Reference;
use crate::model::workspace::SequenceData;

/// The fitted N, K and B of `sensor` per axis and shown variant, beside the reference's N, K.
pub fn fit_table_ui(ui: &mut Ui, report: &AllanReport, sensor: Sensor, shown: &[Variant], reference: Option<&Reference>, dark: bool) {
    let [_, n_unit, k_unit, b_unit] = allan::units(sensor);
    let per = report.curves(sensor);
    let title = match sensor {
        Sensor::Gyro => "Gyroscope",
        Sensor::Acc => "Accelerometer",
    };
    ui.label(RichText::new(format!("{title}: fitted noise, continuous-time")).strong());
    // (value, joint fit, whether the value is only an upper bound: no stretch of the line's slope).
    type Pick = fn(&allan::NoiseFit, usize) -> (f64, f64, bool);
    let rows: [(String, Pick, Option<f64>); 3] = [
        (
            format!("N white-noise density [{n_unit}]"),
            |f, a| (f.noise_density[a], f.joint.noise_density[a], f.noise_density_bound[a]),
            reference.and_then(|r| r.n(sensor)),
        ),
        (
            format!("K bias random walk [{k_unit}]"),
            |f, a| (f.random_walk[a], f.joint.random_walk[a], f.random_walk_bound[a]),
            reference.and_then(|r| r.k(sensor)),
        ),
        (
            format!("B bias instability [{b_unit}]"),
            |f, a| (f.bias_instability[a], f.joint.bias_instability[a], f.bias_instability_bound[a]),
            None,
        ),
    ];
    for (label, pick, reference_value) in &rows {
        ui.label(RichText::new(label).small().strong());
        // One grid per quantity, with fixed columns, so that the three line up.
        egui::Grid::new(("allan-fit", sensor.key(), label.as_str())).striped(true).num_columns(4).min_col_width(74.0).show(ui, |ui| {
            ui.label("");
            for a in AXES {
                ui.label(RichText::new(a).small().strong());
            }
            ui.end_row();
            for &v in shown {
                ui.label(variant_label(v, dark));
                for axis in 0..3 {
                    match per.get(v) {
                        Some(c) => {
                            let (x, joint, bound) = pick(&c.fit, axis);
                            let finite = |x: f64| x.is_finite().then_some(x);
                            let text = if bound { format!("< {}", number(finite(x))) } else { number(finite(x)) };
                            let why = if bound { "\nan upper bound only: the curve has no stretch of this line's slope" } else { "" };
                            ui.label(RichText::new(text).monospace().size(12.0))
                                .on_hover_text(format!("joint weighted least-squares fit: {}{why}", number(finite(joint))));
                        }
                        None => {
                            ui.label(RichText::new("—").monospace().size(12.0));
                        }
                    }
                }
                ui.end_row();
            }
            if let (Some(r), Some(x)) = (reference, reference_value) {
                ui.label(RichText::new(r.source).small().italics());
                for _ in 0..3 {
                    ui.label(RichText::new(number(Some(*x))).monospace().size(12.0).italics());
                }
                ui.end_row();
            }
        });
        ui.add_space(2.0);
    }
    for v in Variant::MEASURED {
        if let Some(why) = per.missing.get(&v) {
            ui.label(RichText::new(format!("{}: {why}", v.label())).small().weak());
        }
    }
}

/// The numbers behind the figure, one row each: every σ(τ) point with its interval, and every
/// fitted value (continuous-time, units in each row), beside the reference's.
pub fn csv(data: &SequenceData, report: &AllanReport) -> String {
    let signal = match report.signal {
        AllanSignal::Error => "error_x_minus_pgt",
        AllanSignal::Raw => "signal_x",
    };
    let mut s = String::from("signal,sensor,variant,axis,quantity,tau_s,value,unit\n");
    let reference = Reference::of(data, report);
    for sensor in Sensor::ALL {
        let [sigma, n_unit, k_unit, b_unit] = allan::ascii_units(sensor);
        let per = report.curves(sensor);
        for v in Variant::MEASURED {
            let Some(c) = per.get(v) else { continue };
            for (axis, a) in AXES.iter().enumerate() {
                for (i, tau) in c.tau_s.iter().enumerate() {
                    for (what, x) in [("adev", c.adev[i][axis]), ("adev_lo", c.adev_lo[i][axis]), ("adev_hi", c.adev_hi[i][axis])] {
                        let _ = writeln!(s, "{signal},{},{},{a},{what},{tau},{x},{sigma}", sensor.key(), v.key());
                    }
                }
                let f = &c.fit;
                for (what, x, unit) in [
                    ("noise_density_N_continuous", f.noise_density[axis], n_unit),
                    ("random_walk_K_continuous", f.random_walk[axis], k_unit),
                    ("bias_instability_B", f.bias_instability[axis], b_unit),
                    ("joint_fit_noise_density_N_continuous", f.joint.noise_density[axis], n_unit),
                    ("joint_fit_random_walk_K_continuous", f.joint.random_walk[axis], k_unit),
                    ("joint_fit_bias_instability_B", f.joint.bias_instability[axis], b_unit),
                ] {
                    let _ = writeln!(s, "{signal},{},{},{a},{what},,{x},{unit}", sensor.key(), v.key());
                }
            }
        }
        if let Some(r) = &reference {
            let source = r.source.split(' ').next().unwrap_or(r.source);
            for (what, x, unit) in [("noise_density_N_continuous", r.n(sensor), n_unit), ("random_walk_K_continuous", r.k(sensor), k_unit)]
            {
                if let Some(x) = x {
                    let _ = writeln!(s, "{signal},{},{source},all,{what},,{x},{unit}", sensor.key());
                }
            }
        }
    }
    s
}

/// The CSV of the selected sequence's figure, computing the report (at once) for `signal`.
pub fn figure_csv(data: &SequenceData, signal: AllanSignal) -> String {
    match &data.prepared {
        Some(p) => csv(data, &allan::of_prepared(p, signal)),
        None => String::from("signal,sensor,variant,axis,quantity,tau_s,value,unit\n"),
    }
}
