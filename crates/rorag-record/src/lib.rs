//! RORAG recordings (MCAP): the message types of every channel with their
//! derived JSON Schemas ([`messages`]), the control loop's [`Record`], the
//! segment writer ([`writer`]) and the names of its files ([`naming`]),
//! reading back ([`reader`]), recovering unfinished files ([`recover`]),
//! the step-by-step inputs a verifier replays ([`steps`]), the simulated
//! knee's own file ([`plant`]), the full-rate sensor batches of a default
//! recording ([`batch`]), the digests that prove its decimated commands
//! ([`digest`]) and the retention budget of a recordings directory
//! ([`retention`]).
//!
//! Depends on the protocol (the payloads it records) and on mcap; not on the
//! daemon: the daemon's recorder thread feeds [`writer::SegmentWriter`], and
//! its `verify-recording` drives its control loop over [`steps::inputs`].

pub mod batch;
pub mod digest;
pub mod messages;
pub mod naming;
pub mod plant;
pub mod reader;
pub mod record;
pub mod recover;
pub mod retention;
pub mod steps;
pub mod writer;

pub use messages::topic;
pub use reader::{Recording, RecordingError, read};
pub use record::Record;
pub use recover::{RecoverError, Recovered, recover};
pub use writer::{Naming, RecordingInfo, SegmentWriter, WriteError, WriterOptions, segment_path};
