//! Run folders on disk: files a killed run never leaves half-written
//! ([`durable`]) and the small CSV tables read with file:line errors ([`csv`]).

pub mod csv;
pub mod durable;
