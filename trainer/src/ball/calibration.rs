//! The two calibrated contact sets ψ̂_c of `eq:ball-dynamics`, selectable as
//! `--contact literature|paper`, fitted to the published figures of
//! `kick-calibration/` (`bk-train calibrate --preset NAME --data-dir DIR`)
//! with a residual for every row the model can be compared with.
//!
//! The model is [`crate::ball::contact`]'s impact (normal restitution falling with
//! the approach speed, a friction limit, a tangential restitution), played
//! through [`crate::ball::fit::predict`]: a point-mass foot on a hollow-shell
//! ball. What each set fits:
//!
//! - `literature`: the normal restitution `e_n(v) = min(1, e_0 − e_slope v)`
//!   through the FIFA Quality Pro drop test (ball on steel, 2 m: COR
//!   0.822–0.880 at 6.25 m/s) and the three boots' mean foot–ball COR at
//!   14 m/s (Taha et al. 2013: 0.47, 0.59, 0.89) — exactly through both where
//!   `e_0 ≤ 1` allows, else `e_0 = 1` and the least-squares slope; the
//!   friction μ as the mean of the ball-on-leather bench tests (0.37–0.63);
//!   the tangential restitution `e_t` so that a kick at the offset of largest
//!   spin (Asai et al. 2002: about 100 mm) that sends the ball at 24 m/s gives
//!   the professional curling kick's `r ω / v` (Barber & Carré 2010: 24 m/s,
//!   106 rad/s).
//! - `paper`: the same restitution and `e_t`, and μ fitted to the seed paper's
//!   own simulated G1 responses (`g1-paper-responses.csv`, the four policies
//!   with spin that strike within 5 cm of the desired patch): for each, the foot's normal speed is solved so that the
//!   model's ball speed is the paper's at the paper's tangential foot speed,
//!   and μ minimises the squared spin residuals (rad/s).
//!
//! `legacy` is the uncalibrated set every run before the calibration used
//! ([`ContactParams::default`]): a run's config without a `contact` field
//! means it, so older runs resume and replay unchanged.

use crate::ball::BallParams;
use crate::ball::contact::ContactParams;
use crate::ball::fit::{Measurement, Setup, predict};
use crate::files::csv::{self, CsvError};
use crate::sim::BallSetup;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A named contact parameter set.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ContactPreset {
    /// The uncalibrated values every run before the calibration used.
    #[default]
    Legacy,
    /// Fitted to the published human-kick and ball figures.
    Literature,
    /// Fitted to the seed paper's simulated G1 responses.
    Paper,
}

/// `--contact NAME`, for a command's arguments (`#[command(flatten)]`): one
/// flag, one default and one help text in every binary.
#[derive(Clone, Copy, Debug, clap::Args)]
pub struct ContactArg {
    /// Foot-ball contact set: `literature` or `paper` (fitted by `bk-train
    /// calibrate`, docs/calibration/), or `legacy` (the uncalibrated set the
    /// shipped policies were trained on). A MuJoCo plant takes its friction.
    #[arg(id = "contact", long = "contact", value_name = "CONTACT", value_enum, default_value_t = ContactPreset::Legacy)]
    pub set: ContactPreset,
}

/// The `literature` set, as [`fit_literature`] fits it on `kick-calibration/`
/// (a test refits it and compares).
pub const LITERATURE: ContactParams = ContactParams {
    restitution: 1.0,
    restitution_slope: 0.024_807,
    restitution_min: 0.4,
    friction: 0.45,
    tangential_restitution: 0.412,
};

/// The `paper` set, as [`fit_paper`] fits it (a test refits it and compares).
pub const PAPER: ContactParams = ContactParams {
    friction: 0.104,
    ..LITERATURE
};

impl ContactPreset {
    /// Every preset, as `--contact` names them.
    pub const ALL: [ContactPreset; 3] = [
        ContactPreset::Legacy,
        ContactPreset::Literature,
        ContactPreset::Paper,
    ];

    /// Its name on the command line and in configs.
    pub fn name(self) -> &'static str {
        match self {
            ContactPreset::Legacy => "legacy",
            ContactPreset::Literature => "literature",
            ContactPreset::Paper => "paper",
        }
    }

    /// Its contact parameters.
    pub fn params(self) -> ContactParams {
        match self {
            ContactPreset::Legacy => ContactParams::default(),
            ContactPreset::Literature => LITERATURE,
            ContactPreset::Paper => PAPER,
        }
    }

    /// The simulator's ball with this contact (everything else as
    /// [`BallSetup::default`]: the regulation ball of the literature rows).
    pub fn ball_setup(self) -> BallSetup {
        BallSetup {
            contact: self.params(),
            ..BallSetup::default()
        }
    }
}

impl std::fmt::Display for ContactPreset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The columns of `impacts.csv`, exactly.
pub const IMPACT_COLUMNS: [&str; 15] = [
    "source_id",
    "kick_type",
    "foot_speed_mps",
    "ball_speed_mps",
    "ball_spin_radps",
    "offset_mm",
    "impact_angle_deg",
    "contact_time_ms",
    "cor",
    "friction",
    "effective_foot_mass_kg",
    "ball_mass_kg",
    "ball_radius_m",
    "where_in_source",
    "notes",
];

/// The columns of `g1-paper-responses.csv`, exactly.
pub const PAPER_COLUMNS: [&str; 8] = [
    "source_id",
    "policy",
    "spin_radps",
    "patch_error_cm",
    "tangential_speed_mps",
    "ball_speed_mps",
    "alignment",
    "where_in_source",
];

/// One row of `impacts.csv`: the cells a source states (empty: `None`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImpactRow {
    /// Line in the file.
    pub line: usize,
    /// The source's id (`sources.md`).
    pub source: String,
    /// What was kicked or measured.
    pub kind: String,
    /// Foot speed, m/s.
    pub foot_speed: Option<f64>,
    /// Ball speed, m/s.
    pub ball_speed: Option<f64>,
    /// Ball spin, rad/s.
    pub ball_spin: Option<f64>,
    /// Offset of the foot's path from the ball's axis, mm.
    pub offset_mm: Option<f64>,
    /// Contact time, ms.
    pub contact_time_ms: Option<f64>,
    /// Coefficient of restitution.
    pub cor: Option<f64>,
    /// Friction coefficient.
    pub friction: Option<f64>,
    /// Ball mass, kg.
    pub ball_mass: Option<f64>,
    /// Ball radius, m.
    pub ball_radius: Option<f64>,
}

/// One row of `g1-paper-responses.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PaperRow {
    /// Line in the file.
    pub line: usize,
    /// The policy.
    pub policy: String,
    /// Spin, rad/s.
    pub spin: Option<f64>,
    /// Patch error, cm.
    pub patch_error_cm: Option<f64>,
    /// Tangential foot speed at impact, m/s.
    pub tangential_speed: Option<f64>,
    /// Ball speed, m/s.
    pub ball_speed: Option<f64>,
}

fn cell(r: &csv::Record, i: usize) -> Result<Option<f64>, CsvError> {
    if r.text(i).is_empty() {
        Ok(None)
    } else {
        r.number(i).map(Some)
    }
}

/// The published kick figures the `literature` set is fitted on, as carried in
/// the repository (`data/kick-calibration/impacts.csv`, sources in
/// `data/kick-calibration/sources.md`).
pub const EMBEDDED_IMPACTS_CSV: &str = include_str!("../../../data/kick-calibration/impacts.csv");

/// The paper's simulated G1 responses the `paper` set is fitted on
/// (`data/kick-calibration/g1-paper-responses.csv`).
pub const EMBEDDED_PAPER_CSV: &str =
    include_str!("../../../data/kick-calibration/g1-paper-responses.csv");

/// Reads `impacts.csv`.
pub fn read_impacts(path: &Path) -> Result<Vec<ImpactRow>, CsvError> {
    parse_impacts(&csv::read(path)?, &path.display().to_string())
}

/// Parses the text of an `impacts.csv` file called `name` (in errors).
pub fn parse_impacts(text: &str, name: &str) -> Result<Vec<ImpactRow>, CsvError> {
    csv::records(text, name, &IMPACT_COLUMNS)?
        .iter()
        .map(|r| {
            Ok(ImpactRow {
                line: r.line,
                source: r.text(0).to_string(),
                kind: r.text(1).to_string(),
                foot_speed: cell(r, 2)?,
                ball_speed: cell(r, 3)?,
                ball_spin: cell(r, 4)?,
                offset_mm: cell(r, 5)?,
                contact_time_ms: cell(r, 7)?,
                cor: cell(r, 8)?,
                friction: cell(r, 9)?,
                ball_mass: cell(r, 11)?,
                ball_radius: cell(r, 12)?,
            })
        })
        .collect()
}

/// Reads `g1-paper-responses.csv`.
pub fn read_paper(path: &Path) -> Result<Vec<PaperRow>, CsvError> {
    parse_paper(&csv::read(path)?, &path.display().to_string())
}

/// Parses the text of a `g1-paper-responses.csv` file called `name`.
pub fn parse_paper(text: &str, name: &str) -> Result<Vec<PaperRow>, CsvError> {
    csv::records(text, name, &PAPER_COLUMNS)?
        .iter()
        .map(|r| {
            Ok(PaperRow {
                line: r.line,
                policy: r.text(1).to_string(),
                spin: cell(r, 2)?,
                patch_error_cm: cell(r, 3)?,
                tangential_speed: cell(r, 4)?,
                ball_speed: cell(r, 5)?,
            })
        })
        .collect()
}

/// One published figure against the model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Residual {
    /// Source id(s).
    pub source: String,
    /// What is compared.
    pub quantity: String,
    /// The published value the fit aims at (a range's midpoint, a mean).
    pub published: f64,
    /// The published spread `[low, high]`, where the rows give one.
    pub spread: Option<(f64, f64)>,
    /// The model's value.
    pub model: f64,
    /// `(model − published) / published` (absolute error when published is 0).
    pub relative_error: f64,
    /// Whether the model can reach this figure at all (if not, `note` says why).
    pub reachable: bool,
    /// How the row is used, or why the model cannot reach it.
    pub note: String,
}

impl Residual {
    fn new(
        source: &str,
        quantity: &str,
        published: f64,
        spread: Option<(f64, f64)>,
        model: f64,
        note: &str,
    ) -> Residual {
        let relative_error = if published != 0.0 {
            (model - published) / published
        } else {
            model - published
        };
        Residual {
            source: source.into(),
            quantity: quantity.into(),
            published,
            spread,
            model,
            relative_error,
            reachable: true,
            note: note.into(),
        }
    }

    fn unreachable(mut self) -> Residual {
        self.reachable = false;
        self
    }

    /// Whether the model lies within the published spread (`None`: no spread).
    pub fn within_spread(&self) -> Option<bool> {
        self.spread
            .map(|(lo, hi)| self.model >= lo - 1e-9 && self.model <= hi + 1e-9)
    }
}

/// A fitted set and its residuals.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Which set.
    pub preset: ContactPreset,
    /// The fitted parameters.
    pub params: ContactParams,
    /// The ball they were fitted with.
    pub ball: BallParams,
    /// The striking leg's effective mass the kicks were played with, kg.
    pub foot_mass: f64,
    /// One row per published figure compared.
    pub residuals: Vec<Residual>,
    /// Rows of the data not compared, and why.
    pub unused: Vec<String>,
}

/// Drop-test impact speed: 2 m onto steel (FIFA Quality Pro), m/s.
pub const DROP_SPEED_MPS: f64 = 6.25;
/// The boots' kick speed in Taha et al. 2013, m/s.
pub const BOOT_SPEED_MPS: f64 = 14.0;
/// The curling kick's ball speed (Barber & Carré 2010), m/s.
pub const CURL_BALL_SPEED_MPS: f64 = 24.0;

fn rows_with<'a>(
    rows: &'a [ImpactRow],
    source: &str,
    cell: impl Fn(&ImpactRow) -> Option<f64> + 'a,
) -> Vec<f64> {
    rows.iter()
        .filter(|r| r.source == source)
        .filter_map(cell)
        .collect()
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len().max(1) as f64
}

fn range(x: &[f64]) -> Option<(f64, f64)> {
    let lo = x.iter().copied().reduce(f64::min)?;
    let hi = x.iter().copied().reduce(f64::max)?;
    Some((lo, hi))
}

/// Golden-section minimum of `f` on `[a, b]` (unimodal `f`), 80 steps.
fn golden(mut a: f64, mut b: f64, f: impl Fn(f64) -> f64) -> f64 {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..80 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

/// The root of increasing `f` on `[a, b]` by bisection (60 steps).
fn bisect(mut a: f64, mut b: f64, f: impl Fn(f64) -> f64) -> f64 {
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        if f(m) < 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// `x` rounded to `1 / per` (`per` a power of ten): the precision a fitted
/// value is pinned and shipped at.
fn round_to(x: f64, per: f64) -> f64 {
    (x * per).round() / per
}

/// The kick model both fits play: the simulator's ball and the striking
/// leg's effective mass at the foot (kg).
fn kick_model() -> (Setup, f64) {
    let setup = Setup {
        ball: BallParams::default(),
        ..Setup::default()
    };
    (setup, BallSetup::default().foot_effective_mass)
}

/// A kick of the model: foot speed, angle to the normal, offset (m).
fn kick(speed: f64, angle_deg: f64, offset: f64, foot_mass: f64) -> Measurement {
    Measurement {
        impact_speed: speed,
        impact_angle_deg: angle_deg,
        offset,
        foot_mass,
        ball_speed: 0.0,
        ball_spin: 0.0,
        source: String::new(),
    }
}

/// The foot speed (m/s) that sends the ball at `ball_speed` in a head-on
/// kick at `offset` (m).
fn foot_speed_for(
    p: &ContactParams,
    setup: &Setup,
    foot_mass: f64,
    offset: f64,
    ball_speed: f64,
) -> f64 {
    bisect(1.0, 80.0, |u| {
        predict(p, setup, &kick(u, 0.0, offset, foot_mass)).0 - ball_speed
    })
}

/// The curling kick of the `literature` fit: at `offset`, the foot speed that
/// sends the ball at [`CURL_BALL_SPEED_MPS`]; returns the model's `r ω / v`.
fn curl_ratio(p: &ContactParams, setup: &Setup, foot_mass: f64, offset: f64) -> f64 {
    let u = foot_speed_for(p, setup, foot_mass, offset, CURL_BALL_SPEED_MPS);
    let (v, w) = predict(p, setup, &kick(u, 0.0, offset, foot_mass));
    setup.ball.radius * w / v
}

/// The offset (m, 0–150 mm) of the largest spin at a fixed foot speed.
fn spin_peak_offset(p: &ContactParams, setup: &Setup, foot_mass: f64, speed: f64) -> f64 {
    (0..=150)
        .map(|mm| mm as f64 * 1e-3)
        .max_by(|a, b| {
            let s = |o: f64| predict(p, setup, &kick(speed, 0.0, o, foot_mass)).1;
            s(*a).total_cmp(&s(*b))
        })
        .unwrap_or(0.0)
}

/// Fits the `literature` set to `impacts.csv` (see the module docs).
pub fn fit_literature(rows: &[ImpactRow]) -> Calibration {
    let (setup, foot_mass) = kick_model();
    let ball = setup.ball;
    let mut res = Vec::new();
    res.extend(ball_residuals(rows, &ball));
    // Restitution: the drop test and the boots.
    let drop = rows_with(rows, "DECATHLON_FIFAPRO_FAQ", |r| r.cor);
    let boots = rows_with(rows, "TAHA2013_IOP", |r| r.cor);
    let (e_drop, e_boot) = (mean(&drop), mean(&boots));
    let (v1, v2) = (DROP_SPEED_MPS, BOOT_SPEED_MPS);
    let mut slope = (e_drop - e_boot) / (v2 - v1);
    let mut e0 = e_drop + slope * v1;
    if e0 > 1.0 {
        // e_0 = 1: least squares of (1 − s v − e)² over both.
        e0 = 1.0;
        slope = (v1 * (1.0 - e_drop) + v2 * (1.0 - e_boot)) / (v1 * v1 + v2 * v2);
    }
    let frictions: Vec<f64> = rows.iter().filter_map(|r| r.friction).collect();
    // Rounded (slope to 1e-6, μ and e_t to 1e-3): what is pinned and shipped.
    let mut p = ContactParams {
        restitution: e0,
        restitution_slope: round_to(slope, 1e6),
        friction: round_to(mean(&frictions), 1e3),
        ..ContactParams::default()
    };
    // e_t: the curling kick's r ω / v at the offset of largest spin.
    let curl = rows
        .iter()
        .find(|r| r.source == "BARBER_CARRE2010_SE")
        .and_then(|r| Some((r.ball_speed?, r.ball_spin?)));
    let asai_offset = rows
        .iter()
        .find(|r| r.source == "ASAI2002_SE_CURVE_I")
        .and_then(|r| r.offset_mm)
        .unwrap_or(100.0)
        * 1e-3;
    let target_ratio = curl.map(|(v, w)| ball.radius * w / v);
    if let Some(target) = target_ratio {
        let et = golden(-1.0, 1.0, |et| {
            let q = ContactParams {
                tangential_restitution: et,
                ..p
            };
            (curl_ratio(&q, &setup, foot_mass, asai_offset) - target).powi(2)
        });
        p.tangential_restitution = round_to(et, 1e3);
    }
    res.push(Residual::new(
        "DECATHLON_FIFAPRO_FAQ",
        "ball-on-steel COR at 6.25 m/s (2 m drop)",
        e_drop,
        range(&drop),
        p.normal_restitution(v1),
        "fitted: e_n(v) through it",
    ));
    let old = rows_with(rows, "ADIDAS_TEAMWARE2013_FIFA", |r| r.cor);
    if !old.is_empty() {
        res.push(Residual::new(
            "ADIDAS_TEAMWARE2013_FIFA",
            "ball-on-steel COR at 6.25 m/s, older FIFA Approved limits",
            mean(&old),
            range(&old),
            p.normal_restitution(v1),
            "check (older, wider criteria)",
        ));
    }
    res.push(Residual::new(
        "TAHA2013_IOP",
        "foot-ball COR at 14 m/s, mean of boots A-C",
        e_boot,
        range(&boots),
        p.normal_restitution(v2),
        "fitted: e_n(v) through it",
    ));
    let friction_spread = range(&frictions);
    for r in rows {
        let Some(f) = r.friction else {
            continue;
        };
        res.push(Residual::new(
            &r.source,
            &format!(
                "friction, {}",
                r.kind.trim_start_matches("bench friction test: ")
            ),
            f,
            friction_spread,
            p.friction,
            "fitted: μ is the rows' mean",
        ));
    }
    if let (Some((v, w)), Some(t)) = (curl, target_ratio) {
        res.push(Residual::new(
            "BARBER_CARRE2010_SE",
            &format!(
                "curling kick r·ω/v ({v} m/s, {w} rad/s) at the {:.0} mm offset",
                asai_offset * 1e3
            ),
            t,
            None,
            curl_ratio(&p, &setup, foot_mass, asai_offset),
            "fitted: e_t",
        ));
        let u = foot_speed_for(&p, &setup, foot_mass, asai_offset, v);
        res.push(Residual::new(
            "ASAI2002_SE_CURVE_I",
            "offset of the largest spin, mm",
            asai_offset * 1e3,
            None,
            spin_peak_offset(&p, &setup, foot_mass, u) * 1e3,
            "check, at the curling kick's foot speed",
        ));
        let spin_at = |mu: f64| {
            let q = ContactParams { friction: mu, ..p };
            predict(&q, &setup, &kick(u, 0.0, asai_offset, foot_mass)).1
        };
        res.push(
            Residual::new(
                "ASAI2002_SE_CURVE_I",
                "spin added by friction 0 -> 1, rad/s (at most)",
                13.0,
                Some((0.0, 13.0)),
                spin_at(1.0) - spin_at(0.0),
                "a rigid impulse at one point: without friction the impulse passes through the \
                 centre and gives no spin, so all the spin is friction's; the ball's local \
                 deformation that spins it at μ ≈ 0 is not modelled",
            )
            .unreachable(),
        );
    }
    res.extend(contact_time_residual(rows));
    let unused = unused_rows(rows);
    Calibration {
        preset: ContactPreset::Literature,
        params: p,
        ball,
        foot_mass,
        residuals: res,
        unused,
    }
}

/// The ball's residuals: the simulator's ball against Law 2's limits (not fitted).
fn ball_residuals(rows: &[ImpactRow], ball: &crate::ball::BallParams) -> Vec<Residual> {
    let mut res = Vec::new();
    // The ball: Law 2's limits.
    if let (Some(law_m), Some(law_r)) = (
        range(&rows_with(rows, "IFAB_LAW2_2023", |r| r.ball_mass)),
        range(&rows_with(rows, "IFAB_LAW2_2023", |r| r.ball_radius)),
    ) {
        res.push(Residual::new(
            "IFAB_LAW2_2023",
            "ball mass, kg",
            0.5 * (law_m.0 + law_m.1),
            Some(law_m),
            ball.mass,
            "the simulator's ball (not fitted)",
        ));
        res.push(Residual::new(
            "IFAB_LAW2_2023",
            "ball radius, m",
            0.5 * (law_r.0 + law_r.1),
            Some(law_r),
            ball.radius,
            "the simulator's ball (not fitted)",
        ));
    }
    res
}

/// The contact time the rows give, which an impulse cannot reproduce.
fn contact_time_residual(rows: &[ImpactRow]) -> Option<Residual> {
    let times: Vec<f64> = rows.iter().filter_map(|r| r.contact_time_ms).collect();
    range(&times).map(|t| {
        Residual::new(
            "BALL_PUNT_ISBS",
            "contact time, ms",
            0.5 * (t.0 + t.1),
            Some(t),
            0.0,
            "an impulse: the impact takes no time (its reaction on the leg is spread over \
                 one 5 ms physics step)",
        )
        .unreachable()
    })
}

/// The rows the fit does not use, and why.
fn unused_rows(rows: &[ImpactRow]) -> Vec<String> {
    vec![
        format!(
            "{} rows of human ball or foot speeds without the other member of the pair: they fix \
             neither the restitution nor the foot's effective mass",
            rows.iter()
                .filter(|r| r.ball_speed.is_some() != r.foot_speed.is_some()
                    && r.ball_spin.is_none()
                    && !r.kind.starts_with("robot"))
                .count()
        ),
        "PEACOCK rows: an Australian-football ball, not a soccer ball".into(),
        "robot rows (PresToe, Robonaldo, the seed paper): not human-kick data; the paper's \
         simulated responses are the `paper` set's"
            .into(),
        "qualitative rows (ANDERSEN2008, IGA_ISBS, SF5_FE_FOOT_MODEL): no value the model \
         produces"
            .into(),
    ]
}

/// The model's spin for a paper row at contact `p`: the foot's normal speed
/// solved so that the ball leaves at the row's speed. `None` for a row
/// without the speeds.
fn paper_spin(p: &ContactParams, setup: &Setup, foot_mass: f64, row: &PaperRow) -> Option<f64> {
    let (ut, vb) = (row.tangential_speed?, row.ball_speed?);
    let at = |un: f64| {
        let speed = (un * un + ut * ut).sqrt();
        let angle = ut.atan2(un).to_degrees();
        predict(p, setup, &kick(speed, angle, 0.0, foot_mass))
    };
    let un = bisect(0.01, 60.0, |un| at(un).0 - vb);
    Some(at(un).1)
}

/// Largest patch error (cm) of a paper row the `paper` fit uses.
pub const PAPER_FIT_PATCH_CM: f64 = 5.0;

/// Whether the `paper` fit uses a row: it spins, its speeds are given, and its
/// strikes land on the desired patch (the off-patch policies strike another
/// part of the ball, which one kick geometry does not stand for).
fn on_patch(r: &PaperRow) -> bool {
    r.spin.is_some_and(|w| w > 0.0)
        && r.tangential_speed.is_some()
        && r.ball_speed.is_some()
        && r.patch_error_cm.is_some_and(|e| e <= PAPER_FIT_PATCH_CM)
}

/// Fits the `paper` set: `literature`'s restitution and `e_t`, μ fitted to
/// the paper's simulated G1 responses (see the module docs).
pub fn fit_paper(rows: &[PaperRow], literature: &ContactParams) -> Calibration {
    let (setup, foot_mass) = kick_model();
    let spinning: Vec<&PaperRow> = rows.iter().filter(|r| on_patch(r)).collect();
    let cost = |mu: f64| {
        let q = ContactParams {
            friction: mu,
            ..*literature
        };
        spinning
            .iter()
            .filter_map(|r| Some((paper_spin(&q, &setup, foot_mass, r)? - r.spin?).powi(2)))
            .sum::<f64>()
    };
    let mu = golden(0.0, 1.0, cost);
    let p = ContactParams {
        friction: round_to(mu, 1e3),
        ..*literature
    };
    let mut res = Vec::new();
    for r in rows {
        let (Some(w), Some(model)) = (r.spin, paper_spin(&p, &setup, foot_mass, r)) else {
            continue;
        };
        let q = format!(
            "spin of '{}', rad/s (tangential {:.2} m/s, ball {:.2} m/s)",
            r.policy,
            r.tangential_speed.unwrap_or_default(),
            r.ball_speed.unwrap_or_default()
        );
        let fitted = on_patch(r);
        let row = Residual::new(
            "BANANAKICK_ZHANG",
            &q,
            w,
            None,
            model,
            if fitted {
                "fitted: μ (the foot's normal speed solved for the ball speed)"
            } else {
                "off the patch: while the contact slides, the model's spin is μ times the \
                 normal impulse (the ball's speed), whatever the foot's tangential speed, so \
                 a fast ball with little or no spin needs another μ; the paper's off-patch \
                 strikes hit another part of the ball"
            },
        );
        res.push(if fitted { row } else { row.unreachable() });
    }
    Calibration {
        preset: ContactPreset::Paper,
        params: p,
        ball: setup.ball,
        foot_mass,
        residuals: res,
        unused: vec![
            "the prior's and the first accepted edit's rows: no foot or ball speed to play".into(),
        ],
    }
}

/// The residual table, as committed under `docs/calibration/`.
pub fn table(c: &Calibration) -> String {
    let p = &c.params;
    let mut s = format!(
        "# Contact set `{}`\n\nFitted: e_0 {:.4}, e_slope {:.6} per m/s, e_min {} (kept), μ {:.3}, e_t {:.3}; \
         ball {} kg, r {} m, hollow shell; the leg's effective mass at the foot {} kg.\n\n\
         | source | figure | published | spread | model | relative error | within spread | use |\n\
         |---|---|---|---|---|---|---|---|\n",
        c.preset,
        p.restitution,
        p.restitution_slope,
        p.restitution_min,
        p.friction,
        p.tangential_restitution,
        c.ball.mass,
        c.ball.radius,
        c.foot_mass
    );
    for r in &c.residuals {
        s.push_str(&format!(
            "| {} | {} | {:.4} | {} | {:.4} | {:+.1} % | {} | {}{} |\n",
            r.source,
            r.quantity,
            r.published,
            r.spread
                .map_or("-".into(), |(lo, hi)| format!("{lo:.4}-{hi:.4}")),
            r.model,
            100.0 * r.relative_error,
            match r.within_spread() {
                Some(true) => "yes",
                Some(false) => "no",
                None => "-",
            },
            if r.reachable { "" } else { "**unreachable**: " },
            r.note
        ));
    }
    s.push_str("\nNot compared:\n");
    for u in &c.unused {
        s.push_str(&format!("- {u}\n"));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_by_name_and_the_legacy_default() {
        use clap::ValueEnum;
        for p in ContactPreset::ALL {
            assert_eq!(ContactPreset::from_str(p.name(), false), Ok(p));
            assert_eq!(serde_json::to_string(&p).unwrap(), format!("\"{p}\""));
        }
        assert!(ContactPreset::from_str("soft", false).is_err());
        assert_eq!(ContactPreset::default().params(), ContactParams::default());
        assert_eq!(ContactPreset::Paper.ball_setup().contact, PAPER);
    }

    #[test]
    fn the_restitution_line_hand_computed() {
        // Through 0.851 at 6.25 m/s and 0.65 at 14 m/s the line has e_0 > 1,
        // so e_0 = 1 and s = (6.25 · 0.149 + 14 · 0.35) / (6.25² + 14²).
        let s = (6.25 * 0.149 + 14.0 * 0.35) / (6.25f64.powi(2) + 196.0);
        let row = |source: &str, cor: f64| ImpactRow {
            line: 0,
            source: source.into(),
            kind: String::new(),
            foot_speed: None,
            ball_speed: None,
            ball_spin: None,
            offset_mm: None,
            contact_time_ms: None,
            cor: Some(cor),
            friction: None,
            ball_mass: None,
            ball_radius: None,
        };
        let rows = [
            row("DECATHLON_FIFAPRO_FAQ", 0.822),
            row("DECATHLON_FIFAPRO_FAQ", 0.880),
            row("TAHA2013_IOP", 0.89),
            row("TAHA2013_IOP", 0.59),
            row("TAHA2013_IOP", 0.47),
        ];
        let c = fit_literature(&rows);
        assert_eq!(c.params.restitution, 1.0);
        // Rounded to 1e-6.
        assert!(
            (c.params.restitution_slope - s).abs() <= 5e-7,
            "{}",
            c.params.restitution_slope
        );
    }

    #[test]
    fn golden_and_bisect_find_hand_known_points() {
        assert!((golden(0.0, 3.0, |x| (x - 1.25).powi(2)) - 1.25).abs() < 1e-9);
        assert!((bisect(0.0, 4.0, |x| x * x - 2.0) - 2f64.sqrt()).abs() < 1e-12);
    }
}
