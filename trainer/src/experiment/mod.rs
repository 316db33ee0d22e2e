//! The runs `bk-train` makes, each resumable from its folder: the imitation
//! prior ([`prior`]), one adaptation of it by RISE or a baseline ([`adapt`]),
//! and the paper's comparison of the methods over seeds ([`compare`]).

pub mod adapt;
pub mod compare;
pub mod prior;
