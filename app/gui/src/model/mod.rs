//! What the window holds: the messages, the time cursor, the settings, the loaded sequences and
//! their evaluations (the workspace), the calibrators and the fleet.

pub mod calibrators;
pub mod cursor;
pub mod fleet;
pub mod message;
pub mod state;
pub mod workspace;
