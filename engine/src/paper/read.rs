//! What the claims and tables read of an evaluation: a sensor's statistics, AVE, ATE, RTE's
//! windows, NN's in-sample marks, and the numbers written as the report writes them.

use crate::report::{format_number, Evaluation, PerWindow};
use crate::signals::{Sensor, Variant};

use super::Combo;

pub(super) fn has_imu(e: &Evaluation) -> bool {
    e.unavailable.is_none() && e.imu_samples > 0
}

pub(super) fn per_sensor(e: &Evaluation, sensor: Sensor) -> &crate::report::PerVariant<crate::metrics::SignalStats> {
    match sensor {
        Sensor::Gyro => &e.signals.gyro,
        Sensor::Acc => &e.signals.acc,
    }
}

pub(super) fn variant_label(e: &Evaluation, sensor: Sensor, v: Variant) -> String {
    let in_sample = match sensor {
        Sensor::Gyro => e.nn_in_sample.gyro,
        Sensor::Acc => e.nn_in_sample.acc,
    };
    if v == Variant::Nn && in_sample.is_some() {
        format!("NN{}", crate::report::IN_SAMPLE_MARK)
    } else {
        v.label().to_string()
    }
}

/// Four significant digits without trailing zeros (`0.1`, `3`, `1.278`, `2.5e-5`).
pub(super) fn num(x: f64) -> String {
    if x.is_infinite() {
        return "∞".into();
    }
    let s = format_number(x);
    let (mantissa, exponent) = s.split_once('e').map_or((s.as_str(), None), |(m, e)| (m, Some(e)));
    let mantissa = if mantissa.contains('.') { mantissa.trim_end_matches('0').trim_end_matches('.') } else { mantissa };
    match exponent {
        Some(e) => format!("{mantissa}e{e}"),
        None => mantissa.to_string(),
    }
}

pub(super) fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

pub(super) fn combo_label(c: &Combo) -> String {
    format!("{}/{}", c[0].label(), c[1].label())
}

pub(super) fn vlabels(vs: &[Variant]) -> String {
    vs.iter().map(|v| v.label()).collect::<Vec<_>>().join(", ")
}

/// Whether NN of the sensors that `variants` (as acc, gyro) involve is in-sample on `e`.
pub(super) fn nn_in_sample(e: &Evaluation, acc: Option<Variant>, gyro: Option<Variant>) -> bool {
    (acc == Some(Variant::Nn) && e.nn_in_sample.acc.is_some()) || (gyro == Some(Variant::Nn) && e.nn_in_sample.gyro.is_some())
}

pub(super) fn stats_of(e: &Evaluation, sensor: Sensor, v: Variant) -> Result<crate::metrics::SignalStats, String> {
    let s = per_sensor(e, sensor);
    s.get(v).copied().ok_or_else(|| format!("no {} {} ({})", sensor.key(), v.label(), s.missing.get(&v).map_or("absent", String::as_str)))
}

pub(super) fn ave_of(e: &Evaluation, v: Variant) -> Result<f64, String> {
    let a = &e.velocity.ave;
    a.get(v).copied().ok_or_else(|| format!("no AVE of {} ({})", v.label(), a.missing.get(&v).map_or("absent", String::as_str)))
}

pub(super) fn window_value(w: Option<&PerWindow>, window_s: u32) -> Option<f64> {
    w.and_then(|w| w.get(&window_s.to_string()).copied().flatten())
}

pub(super) fn rte_windows<'a>(e: &'a Evaluation, c: &Combo) -> Result<&'a PerWindow, String> {
    let key = crate::report::combo_key(c[0], c[1]);
    e.position
        .rte
        .values
        .get(&key)
        .and_then(Option::as_ref)
        .ok_or_else(|| format!("no RTE of {} ({})", combo_label(c), e.position.rte.missing.get(&key).map_or("absent", String::as_str)))
}

pub(super) fn ate_of(e: &Evaluation, acc: Variant, gyro: Variant) -> Result<f64, String> {
    e.position.ate_60s.get(acc, gyro).copied().ok_or_else(|| {
        let key = crate::report::combo_key(acc, gyro);
        format!("no ATE of {}/{} ({})", acc.label(), gyro.label(), e.position.ate_60s.missing.get(&key).map_or("absent", String::as_str))
    })
}

/// Least-squares slope of `y` against `x`.
pub(super) fn slope(points: &[(f64, f64)]) -> Option<f64> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let (mx, my) = (points.iter().map(|p| p.0).sum::<f64>() / n, points.iter().map(|p| p.1).sum::<f64>() / n);
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// `a / b`, infinite where `b` is zero or negative (nothing left to reduce).
pub(super) fn factor(a: f64, b: f64) -> f64 {
    if b > 0.0 {
        a / b
    } else {
        f64::INFINITY
    }
}

pub(super) fn sensor_acc(sensor: Sensor, v: Variant) -> Option<Variant> {
    (sensor == Sensor::Acc).then_some(v)
}

pub(super) fn sensor_gyro(sensor: Sensor, v: Variant) -> Option<Variant> {
    (sensor == Sensor::Gyro).then_some(v)
}
