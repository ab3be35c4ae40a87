//! The bottom layer: the types and rules every other module shares, importing none of them
//! (beside [`crate::error`], [`crate::progress`], [`crate::files`] and [`crate::style`], the
//! other leaves).

pub mod motion;
pub mod noise;
pub mod par;
pub mod per_variant;
pub mod sensor;

use nalgebra::Vector3;

pub use motion::GRAVITY_IN_WORLD;
pub use noise::SensorYamlNoise;
pub use per_variant::PerVariant;
pub use sensor::{Sensor, Variant};

/// A 3-vector in f64, the type of every signal sample.
pub type Vec3 = Vector3<f64>;
