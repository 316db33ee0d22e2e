//! The runs `bk-train` makes, each resumable from its folder: the imitation
//! prior ([`prior`]), one adaptation of it by RISE or a baseline ([`adapt`]),
//! and the paper's comparison of the methods over seeds ([`compare`]); the
//! advance of an adaptation's rounds against its prior over the iterations
//! spent ([`advance`]).

pub mod adapt;
pub mod advance;
pub mod compare;
pub mod prior;
