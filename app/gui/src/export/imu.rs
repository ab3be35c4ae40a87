//! "Export calibrated IMU…": the selected recording written again with NN's calibrator as its
//! IMU, in the format it came in, and the noise model for a VIO beside it (the engine's
//! [`imu_out`]), on a worker with progress and Cancel.

use std::path::PathBuf;
use std::sync::Arc;

use driftlab_engine::imu_out;
use egui::Ui;

use crate::model::calibrators::CalibratorBackend;
use crate::model::message::{Level, Message};
use crate::model::workspace::SequenceData;
use crate::platform::jobs::Job;

/// The export under way, if any: the sequence's name and the job.
#[derive(Default)]
pub struct ImuExport {
    job: Option<(String, Job<driftlab_engine::Result<String>>)>,
}

/// Why `data` cannot be exported with `backend`'s NN calibrator, if so.
fn why_not(
    backend: &Arc<dyn CalibratorBackend>,
    data: Option<&SequenceData>,
) -> Result<(PathBuf, Arc<driftlab_engine::calib::Calibrators>), String> {
    let data = data.ok_or("no sequence selected")?;
    let seq = &data.sequence;
    if seq.imu.is_none() {
        return Err(format!("{} has no IMU data", seq.name));
    }
    let input = imu_out::input_path(seq)
        .ok_or_else(|| format!("{} is not a recording on disk (a synthetic flight, a report, or a file the browser holds)", seq.name))?;
    let set = backend.serving(seq).map_err(|why| format!("no calibrator for {}: {why}", seq.name))?;
    Ok((input, set))
}

impl ImuExport {
    /// Whether an export is under way.
    pub fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// Starts writing `data` calibrated by `backend`'s NN set to `out`, on a worker.
    pub fn start(
        &mut self,
        backend: &Arc<dyn CalibratorBackend>,
        data: &Arc<SequenceData>,
        out: PathBuf,
        repaint: Option<egui::Context>,
    ) -> Result<(), String> {
        let (_, set) = why_not(backend, Some(data))?;
        let calibrator = backend.calibrator_sets().nn_description();
        let data = data.clone();
        let name = data.name().to_string();
        let job = Job::start(&format!("Exporting {name} calibrated"), repaint, move |observer| {
            let exported = imu_out::export(&data.sequence, &set, &calibrator, &out, None, observer)?;
            let noise = match &exported.noise {
                Ok(model) => format!("noise model (Kalibr, OpenVINS, VINS-Mono) from {}", model.from),
                Err(why) => format!("no noise model ({why})"),
            };
            Ok(format!("wrote {} ({} IMU samples calibrated by {calibrator}; {noise})", out.display(), exported.written.samples))
        });
        self.job = Some((name, job));
        Ok(())
    }

    /// Asks the export under way to stop (between blocks of samples, or files): nothing is written.
    pub fn cancel(&self) {
        if let Some((_, job)) = &self.job {
            job.cancel();
        }
    }

    /// Waits (up to `timeout`) for the export under way, and says how it ended.
    pub fn wait(&mut self, timeout: std::time::Duration) -> Option<Message> {
        let (_, job) = self.job.as_mut()?;
        let result = job.wait(timeout)?;
        Some(self.ended(result))
    }

    /// How the export ended, once it has.
    fn poll(&mut self) -> Option<Message> {
        let (name, job) = self.job.as_mut()?;
        match job.poll() {
            Some(result) => Some(self.ended(result)),
            None if job.is_finished() => {
                let text = format!("exporting {name} calibrated: the export's worker stopped without a result");
                self.job = None;
                Some(Message { level: Level::Error, text })
            }
            None => None,
        }
    }

    /// The message of an export's `result`; the export is over.
    fn ended(&mut self, result: driftlab_engine::Result<String>) -> Message {
        let name = self.job.take().map(|(name, _)| name).unwrap_or_default();
        match result {
            Ok(text) => Message { level: Level::Info, text },
            Err(driftlab_engine::Error::Cancelled) => {
                Message { level: Level::Warning, text: format!("exporting {name} calibrated: cancelled: nothing written") }
            }
            Err(e) => Message { level: Level::Error, text: format!("exporting {name} calibrated: {e}") },
        }
    }

    /// The button (or the progress and Cancel of the export under way); a message when one ends.
    pub fn ui(&mut self, ui: &mut Ui, backend: &Arc<dyn CalibratorBackend>, data: Option<&Arc<SequenceData>>) -> Option<Message> {
        let ended = self.poll();
        if let Some((name, job)) = &self.job {
            ui.horizontal(|ui| {
                let p = job.progress();
                ui.add(egui::ProgressBar::new(p.fraction()).text(format!("Exporting {name} calibrated: {}", p.what)).desired_width(360.0));
                if ui.add_enabled(!job.is_cancelling(), egui::Button::new("Cancel")).clicked() {
                    job.cancel();
                }
            });
            return ended;
        }
        let ready = why_not(backend, data.map(|d| d.as_ref()));
        let hover = match &ready {
            Ok((input, _)) => format!(
                "{} calibrated by the set that fills NN, in its format ({}), with imu.yaml (Kalibr), kalibr_imu_chain.yaml (OpenVINS) and vins_imu.yaml (VINS-Mono)",
                input.display(),
                if input.is_dir() { "a EuRoC folder" } else { "the same kind of file" }
            ),
            Err(why) => why.clone(),
        };
        let clicked = ui
            .add_enabled(ready.is_ok(), egui::Button::new("Export calibrated IMU…"))
            .on_hover_text(hover)
            .on_disabled_hover_text(ready.as_ref().err().cloned().unwrap_or_default())
            .clicked();
        if let (true, Ok((input, _)), Some(data)) = (clicked, &ready, data) {
            let suggested = imu_out::default_out(input);
            let name = suggested.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            let out = match suggested.extension() {
                // A folder: chosen where it goes, named after the recording.
                None => crate::platform::dialogs::pick_folder("Where the calibrated recording's folder goes").map(|dir| dir.join(&name)),
                Some(ext) => crate::platform::dialogs::save_file("Calibrated recording", &name, &ext.to_string_lossy()),
            };
            if let Some(out) = out {
                if let Err(text) = self.start(backend, data, out, Some(ui.ctx().clone())) {
                    return Some(Message { level: Level::Error, text });
                }
            }
        }
        ended
    }
}
