//! The few entries of a EuRoC `sensor.yaml` the loader needs: `T_BS` (the sensor's pose in the
//! body frame) and an IMU's declared measurement range. Read line by line rather than with a
//! YAML parser: EuRoC writes OpenCV-style `%YAML:1.0` files that strict parsers refuse.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};

use crate::error::{Error, Result, Warning};

/// `T_BS`, body from sensor: maps coordinates in the sensor's frame to the body's (EuRoC's body
/// frame is the IMU's). `Ok(None)` where the file has no `T_BS`; an error naming the line where
/// its `data` is not 16 numbers of a rigid transform.
pub(crate) fn body_from_sensor(path: &str, bytes: &[u8]) -> Result<Option<Isometry3<f64>>> {
    let text = String::from_utf8_lossy(bytes);
    let lines: Vec<&str> = text.lines().collect();
    let Some(start) = lines.iter().position(|l| l.trim_start().starts_with("T_BS:")) else { return Ok(None) };
    let key_indent = indent(lines[start]);
    // The block: the key's own line, then the lines indented under it.
    let mut block: Vec<(usize, &str)> = vec![(start, lines[start].trim_start().trim_start_matches("T_BS:"))];
    for (i, line) in lines.iter().enumerate().skip(start + 1) {
        let trimmed = line.trim();
        if !trimmed.is_empty() && !trimmed.starts_with('#') && indent(line) <= key_indent {
            break;
        }
        block.push((i, line));
    }
    let Some(&(data_line, _)) = block.iter().find(|(_, l)| l.contains("data:")) else {
        return Err(Error::parse(path, start + 1, "T_BS has no `data: [...]` (16 numbers, row-major)"));
    };
    let mut inside = String::new();
    let mut open = false;
    for &(i, line) in block.iter().filter(|(i, _)| *i >= data_line) {
        let line = strip_comment(line);
        let line = if i == data_line { line.split_once("data:").map_or("", |(_, rest)| rest) } else { line };
        let line = match line.split_once('[') {
            Some((_, rest)) if !open => {
                open = true;
                rest
            }
            _ => line,
        };
        if let Some((numbers, _)) = line.split_once(']') {
            inside.push_str(numbers);
            open = false;
            break;
        }
        inside.push_str(line);
        inside.push(',');
    }
    let line_no = data_line + 1;
    if open {
        return Err(Error::parse(path, line_no, "T_BS data: `[` without a closing `]`"));
    }
    let numbers: Vec<f64> = inside
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|f| !f.is_empty())
        .map(|f| f.parse::<f64>().map_err(|_| Error::parse(path, line_no, format!("T_BS data: `{f}` is not a number"))))
        .collect::<Result<_>>()?;
    if numbers.len() != 16 || numbers.iter().any(|v| !v.is_finite()) {
        return Err(Error::parse(
            path,
            line_no,
            format!("T_BS data: expected 16 finite numbers (4 × 4, row-major), found {}", numbers.len()),
        ));
    }
    let at = |r: usize, c: usize| numbers[r * 4 + c];
    let last_row = [at(3, 0), at(3, 1), at(3, 2), at(3, 3)];
    if last_row.iter().zip([0.0, 0.0, 0.0, 1.0]).any(|(a, b)| (a - b).abs() > 1e-6) {
        return Err(Error::parse(path, line_no, format!("T_BS data: last row {last_row:?} is not [0, 0, 0, 1]: not a rigid transform")));
    }
    let rotation = Matrix3::from_fn(at);
    // EuRoC prints its rotations to about five digits: allow their rounding, nothing more.
    let orthonormal_error = (rotation.transpose() * rotation - Matrix3::identity()).abs().max();
    if orthonormal_error > 1e-3 || rotation.determinant() < 0.0 {
        return Err(Error::parse(
            path,
            line_no,
            format!("T_BS data: the 3 × 3 part is not a rotation (‖RᵀR − I‖ = {orthonormal_error:.1e}, det {:.3})", rotation.determinant()),
        ));
    }
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&rotation));
    Ok(Some(Isometry3::from_parts(Translation3::new(at(0, 3), at(1, 3), at(2, 3)), rotation)))
}

/// The number after `key:` (a top-level scalar such as `gyroscope_range: 34.9`), with its
/// 1-based line; an error naming the line where it is not a positive number.
pub(crate) fn positive_scalar(path: &str, bytes: &[u8], key: &str) -> Result<Option<(usize, f64)>> {
    let text = String::from_utf8_lossy(bytes);
    for (i, line) in text.lines().enumerate() {
        let Some(rest) = line.trim_start().strip_prefix(key).and_then(|r| r.trim_start().strip_prefix(':')) else { continue };
        let value = strip_comment(rest).trim();
        return match value.parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Ok(Some((i + 1, v))),
            _ => Err(Error::parse(path, i + 1, format!("{key}: `{value}` is not a positive number"))),
        };
    }
    Ok(None)
}

/// The text after `key:` at the top level (EuRoC's `comment: VI-Sensor IMU (ADIS16448)` names
/// the IMU), quotes removed; `None` where absent or empty.
pub(crate) fn text(bytes: &[u8], key: &str) -> Option<String> {
    String::from_utf8_lossy(bytes).lines().find_map(|line| {
        let rest = line.strip_prefix(key)?.trim_start().strip_prefix(':')?;
        let value = rest.trim().trim_matches(['"', '\'']);
        (!value.is_empty()).then(|| value.to_string())
    })
}

/// The noise densities and random walks of an IMU's `sensor.yaml` (continuous-time, as
/// Kalibr writes them); `None` where it records none. A value that is not a positive number is
/// warned about with its line and left out: it documents the IMU, loading need not fail on it.
pub(crate) fn noise(path: &str, bytes: &[u8], warnings: &mut Vec<Warning>) -> Option<crate::base::SensorYamlNoise> {
    let mut read = |key: &str| match positive_scalar(path, bytes, key) {
        Ok(v) => v.map(|(_, v)| v),
        Err(Error::Parse { line, reason, .. }) => {
            warnings.push(Warning::new(path, Some(line), format!("{reason}: left out of the noise model")));
            None
        }
        Err(e) => {
            warnings.push(Warning::new(path, None, e.to_string()));
            None
        }
    };
    let noise = crate::base::SensorYamlNoise {
        gyroscope_noise_density: read("gyroscope_noise_density"),
        gyroscope_random_walk: read("gyroscope_random_walk"),
        accelerometer_noise_density: read("accelerometer_noise_density"),
        accelerometer_random_walk: read("accelerometer_random_walk"),
    };
    let any =
        [noise.gyroscope_noise_density, noise.gyroscope_random_walk, noise.accelerometer_noise_density, noise.accelerometer_random_walk]
            .iter()
            .any(Option::is_some);
    any.then_some(noise)
}

fn indent(line: &str) -> usize {
    line.len() - line.trim_start().len()
}

fn strip_comment(line: &str) -> &str {
    line.split_once('#').map_or(line, |(before, _)| before)
}

#[cfg(test)]
mod tests {
    use super::*;

    const LEICA: &str = "# General sensor definitions.\r\nsensor_type: position\r\n\r\n# Sensor extrinsics wrt. the body-frame.\r\nT_BS:\r\n  cols: 4\r\n  rows: 4\r\n  data: [1.0, 0.0, 0.0,  7.48903e-02,\r\n         0.0, 1.0, 0.0, -1.84772e-02,\r\n         0.0, 0.0, 1.0, -1.20209e-01,\r\n         0.0, 0.0, 0.0,  1.0]\r\nrate_hz: 20\r\n";

    #[test]
    fn reads_euroc_t_bs() {
        let t = body_from_sensor("s.yaml", LEICA.as_bytes()).expect("parses").expect("present");
        assert!((t.translation.vector - nalgebra::Vector3::new(7.48903e-02, -1.84772e-02, -1.20209e-01)).norm() < 1e-12);
        assert!(t.rotation.angle() < 1e-12);
        let inline = "T_BS: {cols: 4, rows: 4, data: [0, -1, 0, 1, 1, 0, 0, 2, 0, 0, 1, 3, 0, 0, 0, 1]}\n";
        let t = body_from_sensor("s.yaml", inline.as_bytes()).expect("parses").expect("present");
        let x = t * nalgebra::Point3::new(1.0, 0.0, 0.0);
        assert!((x.coords - nalgebra::Vector3::new(1.0, 3.0, 3.0)).norm() < 1e-12, "{x}");
        assert!(body_from_sensor("s.yaml", b"sensor_type: imu\n").expect("parses").is_none());
    }

    #[test]
    fn refuses_a_bad_t_bs_with_its_line() {
        let short = LEICA.replace("0.0, 0.0, 0.0,  1.0]", "0.0, 0.0, 0.0]");
        let err = body_from_sensor("s.yaml", short.as_bytes()).expect_err("15 numbers");
        assert_eq!(err.to_string(), "s.yaml:8: T_BS data: expected 16 finite numbers (4 × 4, row-major), found 15");
        let skewed = LEICA.replace("data: [1.0, 0.0", "data: [2.0, 0.0");
        let err = body_from_sensor("s.yaml", skewed.as_bytes()).expect_err("not a rotation");
        assert!(err.to_string().starts_with("s.yaml:8: T_BS data: the 3 × 3 part is not a rotation"), "{err}");
        let text = LEICA.replace("-1.84772e-02", "x");
        let err = body_from_sensor("s.yaml", text.as_bytes()).expect_err("text");
        assert!(err.to_string().contains("`x` is not a number"), "{err}");
    }

    #[test]
    fn reads_the_imu_name() {
        let yaml = b"%YAML:1.0\nsensor_type: imu\ncomment: VI-Sensor IMU (ADIS16448)\n  comment: nested\n";
        assert_eq!(text(yaml, "comment").as_deref(), Some("VI-Sensor IMU (ADIS16448)"));
        assert_eq!(text(b"comment: \"\"\n", "comment"), None);
        assert_eq!(text(b"sensor_type: imu\n", "comment"), None);
    }

    #[test]
    fn reads_the_noise_model_and_warns_of_a_bad_value() {
        let yaml = b"gyroscope_noise_density: 1.6968e-04     # [ rad / s / sqrt(Hz) ]\ngyroscope_random_walk: 0\naccelerometer_noise_density: 2.0e-3\n";
        let mut warnings = Vec::new();
        let noise = noise("i.yaml", yaml, &mut warnings).expect("has values");
        assert_eq!(noise.gyroscope_noise_density, Some(1.6968e-4));
        assert_eq!((noise.gyroscope_random_walk, noise.accelerometer_random_walk), (None, None));
        assert_eq!(noise.accelerometer_noise_density, Some(2.0e-3));
        assert_eq!(warnings.len(), 1);
        assert_eq!(warnings[0].to_string(), "i.yaml:2: gyroscope_random_walk: `0` is not a positive number: left out of the noise model");
        assert!(noise_of(b"sensor_type: imu\n").is_none());
    }

    fn noise_of(yaml: &[u8]) -> Option<crate::base::SensorYamlNoise> {
        noise("i.yaml", yaml, &mut Vec::new())
    }

    #[test]
    fn reads_a_positive_scalar() {
        let text = b"gyroscope_range: 52.4 # rad/s\naccelerometer_range: -1\n";
        assert_eq!(positive_scalar("i.yaml", text, "gyroscope_range").expect("ok"), Some((1, 52.4)));
        assert!(positive_scalar("i.yaml", text, "rate_hz").expect("ok").is_none());
        let err = positive_scalar("i.yaml", text, "accelerometer_range").expect_err("negative");
        assert_eq!(err.to_string(), "i.yaml:2: accelerometer_range: `-1` is not a positive number");
    }
}
