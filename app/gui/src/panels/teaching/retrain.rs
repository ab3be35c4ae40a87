//! "Train NN for this unit": the training on a worker (flights of the sliders' unit, then each
//! network in turn) and its part of the panel, with progress, Cancel and what it did.

use std::sync::Arc;

use driftlab_engine::dataset::synthetic::{self, SyntheticConfig};
use driftlab_engine::progress::Observer as _;
use driftlab_engine::{Prepared, Sensor};
use egui::{RichText, Ui};

use super::{same_unit, Retrain, Retrained, TeachingView, RETRAIN_EPOCHS, RETRAIN_FLIGHTS, RETRAIN_FLIGHT_S, RETRAIN_LEARNING_RATE};
use crate::model::calibrators::{CalibratorBackend, TrainRequest};
use crate::model::workspace::SequenceData;
use crate::platform::jobs::JobObserver;

impl TeachingView {
    /// "Train NN for this unit": the button (disabled, with the reason, without calibrators),
    /// what it does, its progress and Cancel, and what it did.
    pub(super) fn retrain_ui(&mut self, ui: &mut Ui) {
        ui.label(RichText::new("Calibration for this unit").strong());
        let status = self.backend.as_ref().map_or_else(|| Err("the calibrators are not ready yet".to_string()), |b| b.status());
        // The browser runs the networks but cannot train them: say so before the click.
        let status =
            if cfg!(target_arch = "wasm32") { status.and(Err(crate::model::calibrators::NO_TRAINING_WEB.to_string())) } else { status };
        let running = matches!(self.retrain, Retrain::Running(_));
        ui.horizontal(|ui| {
            let button = ui.add_enabled(status.is_ok() && !running, egui::Button::new("Train NN for this unit"));
            let button = match &status {
                Err(why) => button.on_disabled_hover_text(why.as_str()),
                Ok(()) => button,
            };
            if button.clicked() {
                if let Some(backend) = self.backend.clone() {
                    self.start_retrain(&backend, Some(ui.ctx().clone()));
                }
            }
            if let Retrain::Running(job) = &self.retrain {
                if ui.add_enabled(!job.is_cancelling(), egui::Button::new("Cancel training")).clicked() {
                    job.cancel();
                }
            }
        });
        let [gyro_epochs, acc_epochs] = RETRAIN_EPOCHS;
        ui.label(
            RichText::new(format!(
                "Generates {RETRAIN_FLIGHTS} flights of {RETRAIN_FLIGHT_S:.0} s with the sliders' error model (other seeds than this \
                 flight's), trains the gyroscope network ({gyro_epochs} epochs) and then the accelerometer network on it \
                 ({acc_epochs} epochs), and evaluates this flight again. Like Calibrators → Train, the new networks then serve NN for \
                 every sequence, replacing the bundled ones; other loaded sequences use them when next evaluated."
            ))
            .weak(),
        );
        if let Err(why) = &status {
            ui.label(RichText::new(why).color(ui.visuals().warn_fg_color));
        }
        match &self.retrain {
            Retrain::Idle => {}
            Retrain::Running(job) => {
                let p = job.progress();
                let stage = if p.done < RETRAIN_FLIGHTS {
                    "generating flights"
                } else if p.done < RETRAIN_FLIGHTS + u64::from(gyro_epochs) {
                    "gyroscope network"
                } else {
                    "accelerometer network"
                };
                ui.add(egui::ProgressBar::new(p.fraction()).show_percentage().text(format!("{stage}: {}", p.what)));
            }
            Retrain::Done(done) => {
                let networks = if done.acc.is_some() { "gyroscope and accelerometer networks" } else { "gyroscope network" };
                let mut text = format!("NN: {networks} trained here for this unit in {:.0} s", done.seconds);
                if done.cancelled {
                    text += if done.acc.is_some() {
                        " (stopped early: the accelerometer network as far as it got)"
                    } else {
                        " (stopped early: the gyroscope network as far as it got; no accelerometer network, so NN has no acceleration)"
                    };
                }
                ui.label(text);
                if !same_unit(&done.unit, &self.flight_config()) {
                    ui.label(RichText::new("The sliders have changed since: NN still calibrates the unit it was trained for.").weak());
                }
            }
            Retrain::Failed(why) => {
                ui.label(RichText::new(why).color(ui.visuals().error_fg_color));
            }
        }
    }
}

/// Trains NN for the unit `unit` describes, through `backend` (what Calibrators → Train does):
/// [`RETRAIN_FLIGHTS`] flights of [`RETRAIN_FLIGHT_S`] with its error model and other seeds,
/// the gyroscope network on them, then the accelerometer network on the new gyroscope network.
/// Progress spans the three stages; a cancel between stages stops before the next.
pub fn retrain_for_unit(backend: &dyn CalibratorBackend, unit: &SyntheticConfig, observer: &JobObserver) -> anyhow::Result<Retrained> {
    let started = std::time::Instant::now();
    let [gyro_epochs, acc_epochs] = RETRAIN_EPOCHS.map(u64::from);
    let mut flights = Vec::new();
    for k in 0..RETRAIN_FLIGHTS {
        anyhow::ensure!(!observer.is_cancelled(), "cancelled before training: NN is unchanged");
        observer.stage(0, gyro_epochs + acc_epochs).progress(k, RETRAIN_FLIGHTS, &format!("flight {} of {RETRAIN_FLIGHTS}", k + 1));
        // Seeds far from the sliders' (0–999), so the teaching flight is never trained on.
        let config = SyntheticConfig {
            name: format!("teaching unit: training flight {}", k + 1),
            seed: 10_000 + 10 * unit.seed + k,
            duration_s: RETRAIN_FLIGHT_S,
            ..unit.clone()
        };
        let sequence = synthetic::generate(&config);
        let prepared = Prepared::new(&sequence)?;
        let evaluation = driftlab_engine::report::evaluate_biases_only(&sequence, "a training flight, not evaluated");
        // Never shown, so outside the workspace's ids.
        flights.push(Arc::new(SequenceData { id: u64::MAX - k, sequence, prepared: Some(prepared), evaluation }));
    }
    anyhow::ensure!(!observer.is_cancelled(), "cancelled before training: NN is unchanged");
    let names: Vec<String> = flights.iter().map(|f| f.name().to_string()).collect();
    let request = |sensor, epochs| TrainRequest { sensor, sequences: names.clone(), epochs, learning_rate: RETRAIN_LEARNING_RATE };
    let gyro = backend.train(&flights, &request(Sensor::Gyro, RETRAIN_EPOCHS[0]), &observer.stage(RETRAIN_FLIGHTS, acc_epochs))?;
    let acc = if observer.is_cancelled() {
        None
    } else {
        Some(backend.train(&flights, &request(Sensor::Acc, RETRAIN_EPOCHS[1]), &observer.stage(RETRAIN_FLIGHTS + gyro_epochs, 0))?)
    };
    Ok(Retrained { unit: unit.clone(), gyro, acc, cancelled: observer.is_cancelled(), seconds: started.elapsed().as_secs_f64() })
}
