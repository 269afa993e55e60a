//! What pymdp 1.0.4's legacy `Agent` constructor makes of what a script leaves out, resolved once
//! for every front end (the Python `uee.Agent` keeps the result as pymdp's attributes):
//!
//! - `num_controls`: each B's last axis (given, it must equal them);
//! - `control_fac_idx`: the factors with more than one control;
//! - `A_factor_list`: every factor for every modality; `B_factor_list`: each factor on itself;
//!   `mb_dict["A_modality_list"]`: per factor, the modalities that depend on it;
//! - `policies`: every combination of the controlled factors' actions for `policy_len` steps;
//! - `C` zeros; `D` the expected value of `pD` when given, else uniform; `E` uniform;
//! - the edge handling under MMP: `policy_sep_prior` wins over `use_BMA` (pymdp sets `use_BMA`
//!   false when both are asked for); neither is refused (pymdp 1.0.4 fails later with neither);
//! - `inference_params`: pymdp ignores the argument and sets its own per algorithm (VANILLA:
//!   10 iterations, `dF` 1, `dF_tol` 0.001, `compute_vfe`; MMP: 10 iterations, gradient descent,
//!   `tau` 0.25), and `inference_horizon` is 1 under VANILLA.

use crate::model::ModelError;

/// The inference algorithm a script asks for (pymdp's `inference_algo`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Algorithm {
    Vanilla,
    Mmp { horizon: usize },
}

/// What a script gave the constructor (`None`: left out).
#[derive(Debug, Clone, Copy)]
pub struct Given<'a> {
    pub num_obs: &'a [usize],
    pub num_states: &'a [usize],
    /// Each B's last axis (its number of actions).
    pub b_actions: &'a [usize],
    pub num_controls: Option<&'a [usize]>,
    pub control_fac_idx: Option<&'a [usize]>,
    pub policies: Option<&'a [Vec<Vec<usize>>]>,
    pub policy_len: usize,
    pub a_factor_list: Option<&'a [Vec<usize>]>,
    pub b_factor_list: Option<&'a [Vec<usize>]>,
    /// `pD`, read only when `D` is left out.
    pub pd: Option<&'a [Vec<f64>]>,
    pub algorithm: Algorithm,
    pub use_bma: bool,
    pub policy_sep_prior: bool,
}

/// pymdp's `inference_params` as its constructor sets them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InferenceParams {
    Vanilla { num_iter: usize, df: f64, df_tol: f64, compute_vfe: bool },
    Mmp { num_iter: usize, grad_descent: bool, tau: f64 },
}

/// The constructor's attributes, every default filled.
#[derive(Debug, Clone, PartialEq)]
pub struct Defaults {
    pub num_controls: Vec<usize>,
    pub control_fac_idx: Vec<usize>,
    pub a_factor_list: Vec<Vec<usize>>,
    pub b_factor_list: Vec<Vec<usize>>,
    pub a_modality_list: Vec<Vec<usize>>,
    /// Whether factor lists were given (pymdp's `factorized`).
    pub factorized: bool,
    /// The policies built from the controls, `None` when the script gave its own.
    pub policies: Option<Vec<Vec<Vec<usize>>>>,
    pub c: Vec<Vec<f64>>,
    pub d: Vec<Vec<f64>>,
    pub e: Vec<f64>,
    pub use_bma: bool,
    pub policy_sep_prior: bool,
    pub inference_horizon: usize,
    pub inference_params: InferenceParams,
}

const MOST_CONTROLS: usize = 1 << 20;

fn invalid(what: &str, why: String) -> ModelError {
    ModelError::Invalid { what: what.into(), why }
}

impl Defaults {
    /// Resolves the constructor's defaults; a `ModelError` names the argument that cannot be.
    pub fn resolve(given: &Given<'_>) -> Result<Self, ModelError> {
        let factors = given.num_states.len();
        let modalities = given.num_obs.len();
        let num_controls = num_controls(given)?;
        let control_fac_idx = match given.control_fac_idx {
            Some(list) => {
                if let Some(&f) = list.iter().find(|&&f| f >= factors) {
                    return Err(invalid(
                        "control_fac_idx",
                        format!("entries must be factors from 0 to {}, got {f}", factors - 1),
                    ));
                }
                if let Some(&f) = list.iter().find(|&&f| num_controls[f] < 2) {
                    return Err(invalid(
                        "control_fac_idx",
                        format!("factor {f} has one control; a controlled factor needs more"),
                    ));
                }
                list.to_vec()
            }
            None => (0..factors).filter(|&f| num_controls[f] > 1).collect(),
        };
        let a_factor_list = given.a_factor_list.map_or_else(|| vec![(0..factors).collect(); modalities], <[_]>::to_vec);
        let b_factor_list = given.b_factor_list.map_or_else(|| (0..factors).map(|f| vec![f]).collect(), <[_]>::to_vec);
        let a_modality_list = (0..factors)
            .map(|f| (0..modalities).filter(|&m| a_factor_list.get(m).is_some_and(|l| l.contains(&f))).collect())
            .collect();
        let policies = match given.policies {
            Some(_) => None,
            None => Some(
                crate::construct_policies(
                    given.num_states,
                    Some(&num_controls),
                    given.policy_len,
                    Some(&control_fac_idx),
                )?
                .into_iter()
                .map(|p| p.steps)
                .collect(),
            ),
        };
        let num_policies = given.policies.map_or_else(|| policies.as_ref().map_or(0, Vec::len), <[_]>::len);
        let (inference_horizon, inference_params) = match given.algorithm {
            Algorithm::Vanilla => {
                (1, InferenceParams::Vanilla { num_iter: 10, df: 1.0, df_tol: 0.001, compute_vfe: true })
            }
            Algorithm::Mmp { horizon } => {
                if !(given.use_bma || given.policy_sep_prior) {
                    return Err(invalid(
                        "inference_algo",
                        "MMP needs use_BMA or policy_sep_prior (pymdp 1.0.4 fails with neither)".into(),
                    ));
                }
                (horizon, InferenceParams::Mmp { num_iter: 10, grad_descent: true, tau: 0.25 })
            }
        };
        Ok(Self {
            num_controls,
            control_fac_idx,
            a_factor_list,
            b_factor_list,
            a_modality_list,
            factorized: given.a_factor_list.is_some() || given.b_factor_list.is_some(),
            policies,
            c: given.num_obs.iter().map(|&n| vec![0.0; n]).collect(),
            d: initial_states(given.num_states, given.pd)?,
            e: vec![1.0 / num_policies as f64; num_policies],
            use_bma: given.use_bma && !given.policy_sep_prior,
            policy_sep_prior: given.policy_sep_prior,
            inference_horizon,
            inference_params,
        })
    }
}

/// `num_controls`: each B's last axis (given, it must be that; pymdp asserts it), each from 1 to
/// 2^20; given policies must fit them.
fn num_controls(given: &Given<'_>) -> Result<Vec<usize>, ModelError> {
    let factors = given.num_states.len();
    let controls = given.b_actions.to_vec();
    if let Some(&c) = controls.iter().find(|&&c| !(1..=MOST_CONTROLS).contains(&c)) {
        return Err(invalid(
            "B",
            format!("each B's last axis (its actions) must be from 1 to {MOST_CONTROLS}, got {c}"),
        ));
    }
    if let Some(c) = given.num_controls {
        if c != controls.as_slice() {
            return Err(invalid("num_controls", format!("must equal each B's last axis, {controls:?}; got {c:?}")));
        }
    }
    for (k, step) in given.policies.unwrap_or_default().iter().flatten().enumerate() {
        if step.len() != factors {
            return Err(invalid(
                "policies",
                format!("step {k} has {} actions; the model has {factors} factors", step.len()),
            ));
        }
        if let Some(f) = (0..factors).find(|&f| step[f] >= controls[f]) {
            return Err(invalid(
                "policies",
                format!("step {k}: action {} for factor {f}, which has {} controls", step[f], controls[f]),
            ));
        }
    }
    Ok(controls)
}

/// `D` when left out: the expected value of `pD` (one count vector per factor), else uniform.
fn initial_states(num_states: &[usize], pd: Option<&[Vec<f64>]>) -> Result<Vec<Vec<f64>>, ModelError> {
    match pd {
        None => Ok(num_states.iter().map(|&n| vec![1.0 / n as f64; n]).collect()),
        Some(pd) => {
            if pd.len() != num_states.len() {
                return Err(invalid("pD", format!("{} arrays for {} factors", pd.len(), num_states.len())));
            }
            pd.iter().map(|p| crate::learning::expected(p, p.len())).collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn given<'a>(num_obs: &'a [usize], num_states: &'a [usize], b_actions: &'a [usize]) -> Given<'a> {
        Given {
            num_obs,
            num_states,
            b_actions,
            num_controls: None,
            control_fac_idx: None,
            policies: None,
            policy_len: 1,
            a_factor_list: None,
            b_factor_list: None,
            pd: None,
            algorithm: Algorithm::Vanilla,
            use_bma: true,
            policy_sep_prior: false,
        }
    }

    #[test]
    fn fills_what_pymdp_fills() {
        let d = Defaults::resolve(&given(&[3, 2], &[2, 4], &[1, 3])).unwrap();
        assert_eq!(d.num_controls, vec![1, 3]);
        assert_eq!(d.control_fac_idx, vec![1]);
        assert_eq!(d.a_factor_list, vec![vec![0, 1], vec![0, 1]]);
        assert_eq!(d.b_factor_list, vec![vec![0], vec![1]]);
        assert_eq!(d.a_modality_list, vec![vec![0, 1], vec![0, 1]]);
        assert_eq!(d.policies.as_ref().unwrap().len(), 3);
        assert_eq!(d.e, vec![1.0 / 3.0; 3]);
        assert_eq!(d.d[1], vec![0.25; 4]);
        assert_eq!(d.c, vec![vec![0.0; 3], vec![0.0; 2]]);
        assert!(!d.factorized);
    }

    #[test]
    fn given_policies_are_kept_and_checked() {
        let policies = vec![vec![vec![0, 2]], vec![vec![1, 0]]];
        let g = Given { policies: Some(&policies), ..given(&[2], &[2, 3], &[2, 3]) };
        let d = Defaults::resolve(&g).unwrap();
        assert_eq!(d.num_controls, vec![2, 3]);
        assert_eq!(d.policies, None);
        assert_eq!(d.e, vec![0.5, 0.5]);
        let wide = vec![vec![vec![0, 3]]];
        assert!(Defaults::resolve(&Given { policies: Some(&wide), ..g }).unwrap_err().to_string().contains("factor 1"));
        let other = Given { num_controls: Some(&[2, 2]), ..g };
        assert!(Defaults::resolve(&other).unwrap_err().to_string().contains("num_controls"));
    }

    #[test]
    fn edge_handling_and_refusals() {
        let mmp = Given { algorithm: Algorithm::Mmp { horizon: 3 }, policy_sep_prior: true, ..given(&[2], &[2], &[2]) };
        let d = Defaults::resolve(&mmp).unwrap();
        assert!(!d.use_bma && d.policy_sep_prior && d.inference_horizon == 3);
        let neither = Given { use_bma: false, policy_sep_prior: false, ..mmp };
        assert!(Defaults::resolve(&neither).unwrap_err().to_string().contains("use_BMA"));
        let bad = Given { b_actions: &[0], ..given(&[2], &[2], &[2]) };
        assert!(Defaults::resolve(&bad).unwrap_err().to_string().contains("last axis"));
        let single = Given { control_fac_idx: Some(&[0]), ..given(&[2], &[2], &[1]) };
        assert!(Defaults::resolve(&single).unwrap_err().to_string().contains("one control"));
        let far = Given { control_fac_idx: Some(&[4]), ..given(&[2], &[2], &[2]) };
        assert!(Defaults::resolve(&far).unwrap_err().to_string().contains("control_fac_idx"));
    }
}
