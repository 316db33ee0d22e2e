//! What a reader looks at: figures ([`plot`]), the run page `report.html`
//! ([`run_page`]), the model report `bk-train model` prints ([`model`]) and
//! where the kicks meet the ball ([`strike`]).

pub mod comparison;
pub mod model;
pub mod plot;
pub mod run_page;
pub mod strike;
