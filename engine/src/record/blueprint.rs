//! The viewer's layout for a recording: per sequence, a tab with the 3D view and the drift plots
//! on the left, and tabs of signal and error plots (one per sensor axis) on the right.

use re_sdk_types::blueprint::archetypes::TimeAxis;
use rerun::blueprint::components::{LinkAxis, PanelState, PlayState, TimeRange};
use rerun::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Grid, Horizontal, SelectionPanel, Spatial3DView, Tabs, TimePanel,
    TimeSeriesView, Vertical,
};
use rerun::datatypes::TimeRangeBoundary;
use rerun::log::{Chunk, LogMsg, RowId};
use rerun::{EntityPath, RecordingStream, TimePoint, Timeline};

use super::{entity, APPLICATION_ID, AXES, TIMELINE_TIME};
use crate::signals::{Sensor, Variant};

/// What one sequence holds, for its layout.
#[derive(Debug, Clone)]
pub(super) struct SequenceLayout {
    /// Sequence name, the root of its entities.
    pub name: String,
    /// Signal variants present, per sensor.
    pub signals: Vec<(Sensor, Variant)>,
    /// Variants with a velocity curve.
    pub velocity: Vec<Variant>,
    /// Variants with an orientation curve.
    pub orientation: Vec<Variant>,
    /// Combinations (`acc_gyro`) the 3D view shows.
    pub shown_in_3d: Vec<String>,
}

/// A contents query that includes exactly `parts`.
fn include(parts: &[&str]) -> String {
    format!("+ {}", entity(parts))
}

/// The views being laid out: the time series among them need their time axis set afterwards.
#[derive(Default)]
struct Views {
    time_series: Vec<EntityPath>,
}

impl Views {
    /// `view` as a container entry, noting its blueprint path.
    fn time_series(&mut self, view: TimeSeriesView) -> ContainerLike {
        let view: ContainerLike = view.into();
        if let ContainerLike::View(v) = &view {
            self.time_series.push(v.blueprint_path());
        }
        view
    }
}

fn sensor_view(views: &mut Views, layout: &SequenceLayout, kind: &str, sensor: Sensor, axis: &str) -> ContainerLike {
    let name = &layout.name;
    let contents: Vec<String> = layout
        .signals
        .iter()
        .filter(|(s, v)| *s == sensor && (kind == "signals" || *v != Variant::Pgt))
        .map(|(_, v)| include(&[name, kind, sensor.key(), v.key(), axis]))
        .collect();
    let title = match kind {
        "signals" => format!("{} {axis} ({})", sensor.key(), sensor.unit()),
        _ => format!("{} {axis}: X − PGT ({})", sensor.key(), sensor.unit()),
    };
    views.time_series(TimeSeriesView::new(title).with_origin(entity(&[name])).with_contents(contents))
}

fn sensor_grid(views: &mut Views, layout: &SequenceLayout, kind: &str, title: &str) -> ContainerLike {
    let mut cells = Vec::new();
    for sensor in [Sensor::Acc, Sensor::Gyro] {
        for axis in AXES {
            cells.push(sensor_view(views, layout, kind, sensor, axis));
        }
    }
    Grid::new(cells).with_grid_columns(3).with_name(title).into()
}

fn sequence(views: &mut Views, layout: &SequenceLayout) -> ContainerLike {
    let name = &layout.name;
    let mut world = vec![include(&[name, "world"]), include(&[name, "world", "gt"]), include(&[name, "world", "gt", "body"])];
    for key in &layout.shown_in_3d {
        world.push(include(&[name, "world", key]));
        world.push(include(&[name, "world", key, "body"]));
    }
    let space = Spatial3DView::new(format!("{name}: trajectories")).with_origin(entity(&[name, "world"])).with_contents(world);
    let velocity = TimeSeriesView::new("velocity error ‖v̂ − v‖ (m/s), GT orientation")
        .with_origin(entity(&[name]))
        .with_contents(layout.velocity.iter().map(|v| include(&[name, "velocity", v.key(), "norm"])));
    let orientation = TimeSeriesView::new("orientation error (°)")
        .with_origin(entity(&[name]))
        .with_contents(layout.orientation.iter().map(|v| include(&[name, "orientation", v.key(), "angle"])));
    let left = Vertical::new([space.into(), views.time_series(velocity), views.time_series(orientation)]).with_row_shares([3.0, 1.2, 1.2]);
    let right = Tabs::new([sensor_grid(views, layout, "signals", "signals"), sensor_grid(views, layout, "errors", "errors X − PGT")]);
    Horizontal::new([left.into(), right.into()]).with_name(name.clone()).with_column_shares([2.0, 3.0]).into()
}

/// The blueprint of a recording of `layouts` (one tab each), and the paths of its time series views.
fn build(layouts: &[SequenceLayout]) -> (Blueprint, Vec<EntityPath>) {
    let mut views = Views::default();
    let tabs: Vec<ContainerLike> = layouts.iter().map(|layout| sequence(&mut views, layout)).collect();
    let blueprint = Blueprint::new(Tabs::new(tabs))
        .with_auto_views(false)
        .with_auto_layout(false)
        .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
        .with_time_panel(
            TimePanel::new().with_timeline(TIMELINE_TIME).with_state(PanelState::Collapsed).with_play_state(PlayState::Paused),
        );
    (blueprint, views.time_series)
}

/// Sends the blueprint of `layouts` to `stream` (made active and the default).
///
/// The viewer's time series plots otherwise open on a window of a minute around the time
/// cursor, all linked; ours show the whole flight, each on its own axis. The Rust blueprint API
/// has no setter for a view's time axis, so the blueprint is built into memory, completed with
/// a `TimeAxis` property per time series view (a documented blueprint archetype), and sent.
pub(super) fn send(stream: &RecordingStream, layouts: &[SequenceLayout]) -> Result<(), String> {
    let (blueprint, time_series) = build(layouts);
    let (scratch, storage) =
        rerun::RecordingStreamBuilder::new(APPLICATION_ID).enabled(true).memory().map_err(|e| format!("blueprint stream: {e}"))?;
    blueprint.send(&scratch, BlueprintActivation { make_active: true, make_default: true }).map_err(|e| e.to_string())?;
    let messages = storage.take();
    let mut activation = None;
    let mut blueprint_store = None;
    let mut blueprint_messages = Vec::new();
    for msg in messages {
        match msg {
            LogMsg::BlueprintActivationCommand(cmd) => activation = Some(cmd),
            LogMsg::SetStoreInfo(ref info) if info.info.store_id.is_blueprint() => {
                blueprint_store = Some(info.info.store_id.clone());
                blueprint_messages.push(msg);
            }
            msg if Some(msg.store_id()) == blueprint_store.as_ref() => blueprint_messages.push(msg),
            _ => {}
        }
    }
    let (Some(activation), Some(store)) = (activation, blueprint_store) else {
        return Err("the blueprint API produced no blueprint store".to_string());
    };
    let whole_flight = TimeAxis::new()
        .with_link(LinkAxis::Independent)
        .with_view_range(TimeRange(rerun::datatypes::TimeRange { start: TimeRangeBoundary::Infinite, end: TimeRangeBoundary::Infinite }));
    let at_start = TimePoint::from([(Timeline::new_sequence("blueprint"), 0)]);
    for view in time_series {
        let chunk = Chunk::builder(view.join(&EntityPath::from_single_string("TimeAxis")))
            .with_archetype(RowId::new(), at_start.clone(), &whole_flight)
            .build()
            .map_err(|e| e.to_string())?;
        blueprint_messages.push(LogMsg::ArrowMsg(store.clone(), chunk.to_arrow_msg().map_err(|e| e.to_string())?));
    }
    stream.send_blueprint(blueprint_messages, activation);
    Ok(())
}
