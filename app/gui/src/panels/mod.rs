//! The panels beside the figures: Tables, Fleet, Calibrators and Teaching. A panel may draw
//! figures' parts (the Teaching panel's Allan and ATE plots); no figure draws a panel.

pub mod calibrators;
pub mod fleet;
pub mod tables;
pub mod teaching;
