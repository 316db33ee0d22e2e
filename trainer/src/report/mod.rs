//! What a reader looks at: figures ([`plot`]), the run page `report.html`
//! ([`run_page`]) and the model report `bk-train model` prints ([`model`]).

pub mod comparison;
pub mod model;
pub mod plot;
pub mod run_page;
