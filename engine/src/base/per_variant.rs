//! A value for each measured variant, with why one is missing.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::Variant;

/// A value for each of RAW, NN and PB, `null` where the variant is absent, with the reason.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PerVariant<T> {
    pub raw: Option<T>,
    pub nn: Option<T>,
    pub pb: Option<T>,
    /// Why a variant is `null`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub missing: BTreeMap<Variant, String>,
}

impl<T> Default for PerVariant<T> {
    fn default() -> Self {
        PerVariant { raw: None, nn: None, pb: None, missing: BTreeMap::new() }
    }
}

impl<T> PerVariant<T> {
    /// The value of a measured variant (`None` for PGT, the reference).
    pub fn get(&self, variant: Variant) -> Option<&T> {
        match variant {
            Variant::Raw => self.raw.as_ref(),
            Variant::Nn => self.nn.as_ref(),
            Variant::Pb => self.pb.as_ref(),
            Variant::Pgt => None,
        }
    }
    pub fn set(&mut self, variant: Variant, value: Option<T>, why: Option<&str>) {
        if value.is_none() {
            self.missing.insert(variant, why.unwrap_or("not computed").to_string());
        }
        match variant {
            Variant::Raw => self.raw = value,
            Variant::Nn => self.nn = value,
            Variant::Pb => self.pb = value,
            Variant::Pgt => {}
        }
    }
}
