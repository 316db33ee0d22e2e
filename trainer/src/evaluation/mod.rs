//! The paper's fixed evaluation protocol (Sec. `sec:setup`): every kick is
//! rescored with one fixed physical-response objective, whatever reward trained it.
//!
//! - [`score`]: `eq:common-score`, `J_max`, the gap, `eq:regret`, joint coverage,
//!   CVaR10 and the per-context win rate;
//! - [`bootstrap`]: seeded 95 % bootstrap intervals;
//! - [`responses`]: the responses CSV (`seed,context,e_patch_m,…`) with
//!   line-numbered errors;
//! - [`summary`]: one row of Table `tab:matched`.

pub mod bootstrap;
pub mod responses;
pub mod score;
pub mod statistics;
pub mod summary;

pub use score::{EvalConstants, Thresholds};
pub use summary::{Summary, summarize};
