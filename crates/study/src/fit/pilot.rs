//! Simulated pilot sessions: a population of synthetic operators run under a pilot schedule,
//! recorded as a fit takes them. Parameter recovery and the pilot phase of an experiment use it.

use serde::{Deserialize, Serialize};
use uee_embodiment::{
    run_session, CueWeighting, OperatorSpec, SessionOptions, SyntheticOperator, UeeConfig, UeeController, Yoked,
};
use uee_rng::Generator;

use super::model::OperatorModel;
use super::{FitError, PilotSession, PilotStep};

/// How the pilot sessions choose settings. Every schedule keeps to the controller's admissible
/// settings (the feedback floor holds in a pilot too).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PilotSchedule {
    /// The UEE controller itself, with the model it has before the fit.
    Uee,
    /// Every admissible setting in turn, `dwell` steps each; operator `i` starts at the `i`-th.
    Balanced,
    /// A uniformly drawn admissible setting every `dwell` steps.
    Random,
}

impl PilotSchedule {
    pub fn name(self) -> &'static str {
        match self {
            Self::Uee => "uee",
            Self::Balanced => "balanced",
            Self::Random => "random",
        }
    }
}

/// Who the pilot operators are.
#[derive(Debug, Clone, PartialEq)]
pub enum PilotPopulation {
    /// Every operator has exactly this model; its type is drawn from the type prior.
    Homogeneous(OperatorModel),
    /// Operators drawn as the study draws them (per-operator rate factors and noise).
    Drawn(OperatorSpec),
}

/// A pilot: how many operators, how many steps each, under which schedule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PilotPlan {
    pub operators: usize,
    pub steps: usize,
    pub schedule: PilotSchedule,
    pub dwell: usize,
}

/// Stream tags, apart from the study's streams.
const OPERATOR_STREAM: u64 = 7_701;
const SCHEDULE_STREAM: u64 = 7_702;

/// Runs the pilot: operator `i` draws from stream `[seed, 7701, i]`, a random schedule from
/// `[seed, 7702, i]`.
pub fn simulate_pilot(
    population: &PilotPopulation,
    plan: &PilotPlan,
    controller: &UeeConfig,
    seed: u64,
) -> Result<Vec<PilotSession>, FitError> {
    if plan.dwell == 0 || plan.steps == 0 || plan.operators == 0 {
        return Err(FitError::Parameter("a pilot needs operators, steps and a dwell of at least 1".into()));
    }
    let sim = |e: &dyn std::fmt::Display| FitError::Model(format!("pilot: {e}"));
    let design = controller.build().map_err(|e| sim(&e))?;
    let admissible = design.admissible().to_vec();
    let mut sessions = Vec::with_capacity(plan.operators);
    for i in 0..plan.operators {
        let mut rng = Generator::from_entropy(&[seed, OPERATOR_STREAM, i as u64]);
        let mut op = match population {
            PilotPopulation::Homogeneous(m) => {
                let w = rng.choice_p(&m.type_prior).map_err(|e| sim(&e))?;
                SyntheticOperator::with_model(m.model, CueWeighting::Continuous(m.types[w]), rng)
            }
            PilotPopulation::Drawn(spec) => SyntheticOperator::draw(spec, None, rng),
        }
        .map_err(|e| sim(&e))?;
        let blocks = plan.steps.div_ceil(plan.dwell);
        let mut schedule_rng = Generator::from_entropy(&[seed, SCHEDULE_STREAM, i as u64]);
        let mut block_setting = |b: usize| -> Result<usize, FitError> {
            Ok(match plan.schedule {
                PilotSchedule::Random => *schedule_rng.choice(&admissible).map_err(|e| sim(&e))?,
                _ => admissible[(i + b) % admissible.len()],
            })
        };
        let record = match plan.schedule {
            PilotSchedule::Uee => run_session(&mut op, &mut UeeController::new(&design), plan.steps, &TRACE),
            _ => {
                let mut schedule = Vec::with_capacity(plan.steps);
                for b in 0..blocks {
                    let s = block_setting(b)?;
                    schedule.extend(std::iter::repeat_n(s, plan.dwell));
                }
                schedule.truncate(plan.steps);
                let mut yoked = Yoked::new(schedule).map_err(|e| sim(&e))?;
                run_session(&mut op, &mut yoked, plan.steps, &TRACE)
            }
        }
        .map_err(|e| sim(&e))?;
        let steps = record
            .settings
            .iter()
            .zip(&record.observations)
            .map(|(&s, &bins)| PilotStep { setting: usize::from(s), bins })
            .collect();
        sessions.push(PilotSession { operator: format!("pilot-{i}"), steps });
    }
    Ok(sessions)
}

const TRACE: SessionOptions = SessionOptions { record_beliefs: false, record_trace: true };
