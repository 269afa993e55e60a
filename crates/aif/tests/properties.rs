//! Properties any correct mean-field active-inference engine has, on random models.

use proptest::prelude::*;
use uee_aif::{Agent, AgentOptions, Beliefs, Counts, LearningOptions, Model, ModelBuilder, Policy, StatefulAgent};

/// Normalizes consecutive groups over the first axis: `raw` has `outcomes * columns` entries.
fn stochastic(raw: &[f64], outcomes: usize) -> Vec<f64> {
    let columns = raw.len() / outcomes;
    let mut out = raw.to_vec();
    for c in 0..columns {
        let total: f64 = (0..outcomes).map(|o| raw[o * columns + c]).sum();
        for o in 0..outcomes {
            out[o * columns + c] = raw[o * columns + c] / total;
        }
    }
    out
}

/// A random model with two factors (sizes n0, n1; two controls each) and two modalities: the first
/// depends on both factors, the second on factor 1 only.
#[derive(Debug, Clone)]
struct Spec {
    n: [usize; 2],
    outcomes: [usize; 2],
    a0: Vec<f64>,
    a1: Vec<f64>,
    b0: Vec<f64>,
    b1: Vec<f64>,
    c0: Vec<f64>,
    d0: Vec<f64>,
    d1: Vec<f64>,
}

fn spec() -> impl Strategy<Value = Spec> {
    (2usize..5, 2usize..4, 2usize..4, 2usize..4).prop_flat_map(|(n0, n1, o0, o1)| {
        let w = || 0.05f64..1.0;
        (
            prop::collection::vec(w(), o0 * n0 * n1),
            prop::collection::vec(w(), o1 * n1),
            prop::collection::vec(w(), n0 * n0 * 2),
            prop::collection::vec(w(), n1 * n1 * 2),
            prop::collection::vec(-2.0f64..2.0, o0),
            prop::collection::vec(w(), n0),
            prop::collection::vec(w(), n1),
        )
            .prop_map(move |(a0, a1, b0, b1, c0, d0, d1)| Spec {
                n: [n0, n1],
                outcomes: [o0, o1],
                a0: stochastic(&a0, o0),
                a1: stochastic(&a1, o1),
                b0: stochastic(&b0, n0),
                b1: stochastic(&b1, n1),
                c0,
                d0: stochastic(&d0, n0),
                d1: stochastic(&d1, n1),
            })
    })
}

fn build(s: &Spec) -> Model {
    ModelBuilder::new()
        .factor("x", s.n[0], 2)
        .factor("y", s.n[1], 2)
        .likelihood("m0", s.outcomes[0], &["x", "y"], s.a0.clone())
        .likelihood("m1", s.outcomes[1], &["y"], s.a1.clone())
        .transition("x", &["x"], s.b0.clone())
        .transition("y", &["y"], s.b1.clone())
        .preference("m0", s.c0.clone())
        .initial("x", s.d0.clone())
        .initial("y", s.d1.clone())
        .build()
        .unwrap()
}

fn one_step_agent(model: Model) -> Agent {
    let policies = (0..2).flat_map(|a| (0..2).map(move |b| Policy::one_step(vec![a, b]))).collect();
    Agent::new(model, AgentOptions::new(policies)).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Inference, prediction and policy evaluation into buffers give the same values, bit for
    /// bit, as the calls that return new ones, whatever the buffers held (another model's sizes,
    /// stale values); on an error the buffer is left as it was.
    #[test]
    fn beliefs_into_buffers_equal_new_beliefs(s in spec(), o0 in 0usize..3, o1 in 0usize..3, a in 0usize..2) {
        let agent = one_step_agent(build(&s));
        let obs = [o0 % s.outcomes[0], o1 % s.outcomes[1]];
        let prior = agent.initial_beliefs();
        let q = agent.infer_states(&obs, &prior).unwrap();
        let stale = Beliefs::new(vec![vec![0.5; 7], vec![f64::NAN; 1], vec![1.0]]);
        let mut buffer = stale.clone();
        agent.infer_states_into(&obs, &prior, &mut buffer).unwrap();
        prop_assert_eq!(&buffer, &q);
        // Again into the same buffer (its own sizes now).
        agent.infer_states_into(&obs, &prior, &mut buffer).unwrap();
        prop_assert_eq!(&buffer, &q);
        let next = agent.predict(&q, &[a, 1 - a]).unwrap();
        let mut predicted = stale.clone();
        agent.predict_into(&q, &[a, 1 - a], &mut predicted).unwrap();
        prop_assert_eq!(&predicted, &next);
        let eval = agent.infer_policies(&q).unwrap();
        let mut evaluated = uee_aif::PolicyEvaluation { g: vec![f64::NAN; 9], ..Default::default() };
        agent.infer_policies_into(&q, &mut evaluated).unwrap();
        prop_assert_eq!(&evaluated, &eval);
        agent.infer_policies_into(&next, &mut evaluated).unwrap();
        prop_assert_eq!(&evaluated, &agent.infer_policies(&next).unwrap());
        // Each policy's first step, as predict gives it.
        let mut first_steps = vec![stale.clone(); 7];
        agent.infer_policies_with_first_steps(&q, &mut evaluated, &mut first_steps).unwrap();
        prop_assert_eq!(&evaluated, &eval);
        prop_assert_eq!(first_steps.len(), agent.policies().len());
        for (policy, step) in agent.policies().iter().zip(&first_steps) {
            prop_assert_eq!(step, &agent.predict(&q, &policy.steps[0]).unwrap());
        }
        let mut untouched = stale.clone();
        prop_assert!(agent.infer_states_into(&[obs[0], 9], &prior, &mut untouched).is_err());
        prop_assert!(agent.predict_into(&q, &[a, 5], &mut untouched).is_err());
        prop_assert_eq!(format!("{untouched:?}"), format!("{stale:?}"));
    }

    /// The tables the engine makes from A and B are remade after learning: a learning agent
    /// infers exactly (bit for bit) as an agent built afresh from its counts. Counts of strength
    /// 1e16 are so large that many increments leave them as they were (below half a unit in
    /// their last place): the columns of A that changed and those that did not.
    #[test]
    fn a_learning_agent_infers_as_one_built_from_its_counts(
        s in spec(),
        steps in prop::collection::vec((0usize..3, 0usize..3), 1..4),
        next in (0usize..3, 0usize..3),
        strength in prop_oneof![Just(3.0), Just(1e16)],
    ) {
        let model = build(&s);
        let counts = Counts {
            pa: Some(model.modalities.iter().map(|m| m.likelihood.iter().map(|x| strength * x).collect()).collect()),
            pb: Some(model.transitions.iter().map(|t| t.tensor.iter().map(|x| strength * x).collect()).collect()),
            pd: None,
        };
        let options = one_step_agent(model.clone()).options().clone();
        let mut learner = StatefulAgent::new(model.clone(), options.clone(), counts, LearningOptions::default()).unwrap();
        let clamp = |(o0, o1): (usize, usize)| vec![o0 % s.outcomes[0], o1 % s.outcomes[1]];
        for &obs in &steps {
            let before = learner.qs().cloned().unwrap_or_else(|| learner.agent().initial_beliefs());
            learner.infer_states(&clamp(obs)).unwrap();
            learner.infer_policies().unwrap();
            learner.sample_action(None).unwrap();
            learner.update_a(&clamp(obs)).unwrap();
            learner.update_b(&before).unwrap();
        }
        let learned = learner.counts();
        let fresh = Agent::new(model.with_parameters(learned.pa.as_deref(), learned.pb.as_deref(), None).unwrap(), options).unwrap();
        let learning = learner.agent();
        prop_assert_eq!(&learning.model().modalities, &fresh.model().modalities);
        prop_assert_eq!(&learning.model().transitions, &fresh.model().transitions);
        let prior = learning.predict(learner.qs().unwrap(), &[0, 1]).unwrap();
        prop_assert_eq!(&prior, &fresh.predict(learner.qs().unwrap(), &[0, 1]).unwrap());
        let q = learning.infer_states(&clamp(next), &prior).unwrap();
        prop_assert_eq!(&q, &fresh.infer_states(&clamp(next), &prior).unwrap());
        // An observation seen while learning (its log-likelihood was kept under the old A).
        prop_assert_eq!(learning.infer_states(&clamp(steps[0]), &prior).unwrap(), fresh.infer_states(&clamp(steps[0]), &prior).unwrap());
        prop_assert_eq!(learning.infer_policies(&q).unwrap(), fresh.infer_policies(&q).unwrap());
    }

    /// The log-likelihoods kept per joint observation (here of two modalities on the same
    /// factors, and one on one factor) and, in a model of one group, the first sweep's
    /// expectations are those of the observation: every joint observation, inferred in a
    /// shuffled order under one prior and then under another (the second from what was kept),
    /// gives the posterior of the same observation as one-hot distributions (computed afresh).
    #[test]
    fn kept_log_likelihoods_belong_to_their_observation(s in spec(), seed in 0u64..1000) {
        let reversed = stochastic(&s.a0.iter().rev().copied().collect::<Vec<_>>(), s.outcomes[0]);
        let (n0, n1) = (s.outcomes[0], s.outcomes[1]);
        let base = || {
            ModelBuilder::new()
                .factor("x", s.n[0], 2)
                .factor("y", s.n[1], 2)
                .likelihood("m0", n0, &["x", "y"], s.a0.clone())
                .likelihood("m2", n0, &["x", "y"], reversed.clone())
                .transition("x", &["x"], s.b0.clone())
                .transition("y", &["y"], s.b1.clone())
                .initial("x", s.d0.clone())
                .initial("y", s.d1.clone())
        };
        let two_groups = one_step_agent(base().likelihood("m1", n1, &["y"], s.a1.clone()).build().unwrap());
        let one_group = one_step_agent(base().build().unwrap());
        let mut all: Vec<[usize; 3]> =
            (0..n0).flat_map(|a| (0..n0).flat_map(move |b| (0..n1).map(move |c| [a, b, c]))).collect();
        let mut state = seed;
        for i in (1..all.len()).rev() {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            all.swap(i, (state >> 33) as usize % (i + 1));
        }
        let one_hot = |o: usize, n: usize| (0..n).map(|i| f64::from(u8::from(i == o))).collect::<Vec<_>>();
        for (agent, modalities) in [(&two_groups, 3), (&one_group, 2)] {
            let first = agent.initial_beliefs();
            let second = agent.predict(&first, &[1, 0]).unwrap();
            for prior in [&first, &second] {
                for obs in &all {
                    let obs = &obs[..modalities];
                    let sizes = [n0, n0, n1];
                    let distributions: Vec<Vec<f64>> = obs.iter().zip(sizes).map(|(&o, n)| one_hot(o, n)).collect();
                    prop_assert_eq!(
                        agent.infer_states(obs, prior).unwrap(),
                        agent.infer_states_distributional(&distributions, prior).unwrap(),
                        "observation {:?}", obs
                    );
                }
            }
        }
    }

    /// A factor whose action every policy's first step shares is predicted once for all of them:
    /// each policy's G and first step are those of an agent whose policies do not share it.
    #[test]
    fn policies_sharing_a_first_action_are_evaluated_as_alone(s in spec(), o0 in 0usize..3, o1 in 0usize..3, b in 0usize..2) {
        let model = build(&s);
        let sharing = vec![Policy::one_step(vec![0, b]), Policy::one_step(vec![1, b])];
        let mut apart = sharing.clone();
        apart.push(Policy::one_step(vec![0, 1 - b]));
        let shared = Agent::new(model.clone(), AgentOptions::new(sharing)).unwrap();
        let alone = Agent::new(model, AgentOptions::new(apart)).unwrap();
        let q = shared.infer_states(&[o0 % s.outcomes[0], o1 % s.outcomes[1]], &shared.initial_beliefs()).unwrap();
        let (mut e1, mut e2) = (uee_aif::PolicyEvaluation::default(), uee_aif::PolicyEvaluation::default());
        let (mut f1, mut f2) = (Vec::new(), Vec::new());
        shared.infer_policies_with_first_steps(&q, &mut e1, &mut f1).unwrap();
        alone.infer_policies_with_first_steps(&q, &mut e2, &mut f2).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        prop_assert_eq!(bits(&e1.g), bits(&e2.g[..2]));
        prop_assert_eq!(bits(&e1.utility), bits(&e2.utility[..2]));
        prop_assert_eq!(bits(&e1.info_gain), bits(&e2.info_gain[..2]));
        prop_assert_eq!(&f1[..], &f2[..2]);
        for (policy, step) in shared.policies().iter().zip(&f1) {
            prop_assert_eq!(step, &shared.predict(&q, &policy.steps[0]).unwrap());
        }
    }

    #[test]
    fn posteriors_are_distributions(s in spec(), o0 in 0usize..3, o1 in 0usize..3) {
        let (o0, o1) = (o0 % s.outcomes[0], o1 % s.outcomes[1]);
        let agent = one_step_agent(build(&s));
        let q = agent.infer_states(&[o0, o1], &agent.initial_beliefs()).unwrap();
        for f in 0..2 {
            let total: f64 = q[f].iter().sum();
            prop_assert!((total - 1.0).abs() < 1e-12);
            prop_assert!(q[f].iter().all(|&p| (0.0..=1.0).contains(&p)));
        }
        let eval = agent.infer_policies(&q).unwrap();
        prop_assert!((eval.q_pi.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn one_factor_gives_the_exact_bayesian_posterior(
        n in 2usize..6, raw_a in prop::collection::vec(0.05f64..1.0, 18), raw_d in prop::collection::vec(0.05f64..1.0, 6), o in 0usize..3,
    ) {
        let a = stochastic(&raw_a[..3 * n], 3);
        let d = stochastic(&raw_d[..n], n);
        let b: Vec<f64> = (0..n * n).map(|k| if k / n == k % n { 1.0 } else { 0.0 }).collect();
        let model = ModelBuilder::new().factor("x", n, 1).likelihood("m", 3, &["x"], a.clone())
            .transition("x", &["x"], b).initial("x", d.clone()).build().unwrap();
        let agent = Agent::new(model, AgentOptions::new(vec![Policy::one_step(vec![0])])).unwrap();
        let q = agent.infer_states(&[o], &agent.initial_beliefs()).unwrap();
        let joint: Vec<f64> = (0..n).map(|x| d[x] * a[o * n + x]).collect();
        let z: f64 = joint.iter().sum();
        for x in 0..n {
            prop_assert!((q[0][x] - joint[x] / z).abs() < 1e-12, "state {}: {} vs {}", x, q[0][x], joint[x] / z);
        }
    }

    #[test]
    fn relabelling_a_factor_permutes_the_result(s in spec(), o0 in 0usize..3, o1 in 0usize..3, rot in 1usize..4) {
        let (o0, o1) = (o0 % s.outcomes[0], o1 % s.outcomes[1]);
        let [n0, n1] = s.n;
        let perm: Vec<usize> = (0..n0).map(|x| (x + rot) % n0).collect(); // new label of old state x
        let mut p = s.clone();
        for o in 0..s.outcomes[0] {
            for x in 0..n0 {
                for y in 0..n1 {
                    p.a0[(o * n0 + perm[x]) * n1 + y] = s.a0[(o * n0 + x) * n1 + y];
                }
            }
        }
        for x2 in 0..n0 {
            for x in 0..n0 {
                for u in 0..2 {
                    p.b0[(perm[x2] * n0 + perm[x]) * 2 + u] = s.b0[(x2 * n0 + x) * 2 + u];
                }
            }
        }
        for x in 0..n0 {
            p.d0[perm[x]] = s.d0[x];
        }
        let (base, relabelled) = (one_step_agent(build(&s)), one_step_agent(build(&p)));
        let q = base.infer_states(&[o0, o1], &base.initial_beliefs()).unwrap();
        let qp = relabelled.infer_states(&[o0, o1], &relabelled.initial_beliefs()).unwrap();
        for x in 0..n0 {
            prop_assert!((q[0][x] - qp[0][perm[x]]).abs() < 1e-12);
        }
        for y in 0..n1 {
            prop_assert!((q[1][y] - qp[1][y]).abs() < 1e-12);
        }
        let (e, ep) = (base.infer_policies(&q).unwrap(), relabelled.infer_policies(&qp).unwrap());
        for k in 0..4 {
            prop_assert!((e.g[k] - ep.g[k]).abs() < 1e-10);
        }
    }

    #[test]
    fn a_two_step_policy_is_two_one_step_evaluations(s in spec(), o0 in 0usize..3, a in 0usize..2, b in 0usize..2, c in 0usize..2, d in 0usize..2) {
        let o0 = o0 % s.outcomes[0];
        let model = build(&s);
        let deep = Agent::new(model.clone(), AgentOptions::new(vec![Policy { steps: vec![vec![a, b], vec![c, d]] }])).unwrap();
        let first = Agent::new(model.clone(), AgentOptions::new(vec![Policy::one_step(vec![a, b])])).unwrap();
        let second = Agent::new(model, AgentOptions::new(vec![Policy::one_step(vec![c, d])])).unwrap();
        let q = deep.infer_states(&[o0, 0], &deep.initial_beliefs()).unwrap();
        let q1: Beliefs = first.predict(&q, &[a, b]).unwrap();
        let g = deep.infer_policies(&q).unwrap().g[0];
        let g1 = first.infer_policies(&q).unwrap().g[0];
        let g2 = second.infer_policies(&q1).unwrap().g[0];
        prop_assert!((g - (g1 + g2)).abs() < 1e-12, "{} vs {} + {}", g, g1, g2);
    }
}

/// A negative rate can empty a column of counts, which only its normalization finds: the update
/// is refused and changes nothing, neither the counts nor A or B.
#[test]
fn a_learning_step_that_empties_a_column_changes_nothing() {
    let model = ModelBuilder::new()
        .factor("x", 2, 2)
        .likelihood("o", 2, &["x"], vec![1.0, 0.0, 0.0, 1.0])
        // [next, prev, control]: control 0 keeps the state, control 1 moves to state 1.
        .transition("x", &["x"], vec![1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
        .build()
        .unwrap();
    let counts = Counts {
        pa: Some(vec![vec![1.0, 0.0, 0.0, 1.0]]),
        pb: Some(vec![vec![1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0]]),
        pd: None,
    };
    let policies = vec![Policy::one_step(vec![0]), Policy::one_step(vec![1])];
    let learning = LearningOptions { lr_pa: -1.0, lr_pb: -1.0, ..LearningOptions::default() };
    let mut agent = StatefulAgent::new(model, AgentOptions::new(policies), counts.clone(), learning).unwrap();
    // Outcome 0 makes the belief in state 0 exactly 1: A's column 0 would lose its only count.
    agent.infer_states(&[0]).unwrap();
    assert_eq!(agent.qs().unwrap().factors[0][0], 1.0);
    let (a, b) = (agent.agent().model().modalities.clone(), agent.agent().model().transitions.clone());
    let err = agent.update_a(&[0]).unwrap_err().to_string();
    assert!(err.contains("has no counts"), "{err}");
    assert_eq!(agent.counts(), &counts);
    assert_eq!(agent.agent().model().modalities, a);
    // Staying in state 0 under control 0 would empty B's column (prev 0, control 0) the same way.
    agent.infer_policies().unwrap();
    agent.sample_action(None).unwrap();
    assert_eq!(agent.action(), Some(&[0][..]));
    let before = agent.qs().unwrap().clone();
    agent.infer_states(&[0]).unwrap();
    let err = agent.update_b(&before).unwrap_err().to_string();
    assert!(err.contains("has no counts"), "{err}");
    assert_eq!(agent.counts(), &counts);
    assert_eq!(agent.agent().model().transitions, b);
}

#[test]
fn malformed_tensors_are_named() {
    let err = ModelBuilder::new()
        .factor("x", 2, 1)
        .likelihood("m", 2, &["x"], vec![0.5, 0.2, 0.5, 0.7])
        .transition("x", &["x"], vec![1.0, 0.0, 0.0, 1.0])
        .build()
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("A[m]") && err.contains("outcome axis") && err.contains("[1]") && err.contains("0.89"),
        "{err}"
    );
    let err = ModelBuilder::new()
        .factor("x", 2, 1)
        .likelihood("m", 2, &["x"], vec![0.5, 0.5, 0.5])
        .transition("x", &["x"], vec![1.0, 0.0, 0.0, 1.0])
        .build()
        .unwrap_err()
        .to_string();
    assert!(err.contains("A[m]") && err.contains("needs 4"), "{err}");
    let err = ModelBuilder::new()
        .factor("x", 2, 1)
        .likelihood("m", 2, &["x"], vec![1.5, 0.5, -0.5, 0.5])
        .transition("x", &["x"], vec![1.0, 0.0, 0.0, 1.0])
        .build()
        .unwrap_err()
        .to_string();
    assert!(err.contains("A[m][1, 0]") && err.contains("non-negative"), "{err}");
    let err = ModelBuilder::new()
        .factor("x", 2, 1)
        .likelihood("m", 2, &["y"], vec![1.0, 0.0, 0.0, 1.0])
        .build()
        .unwrap_err()
        .to_string();
    assert!(err.contains("\"y\""), "{err}");
    let err =
        ModelBuilder::new().factor("x", 2, 1).likelihood("m", 2, &["x"], vec![1.0, 0.0, 0.0, 1.0]).build().unwrap_err();
    assert_eq!(err.to_string(), "factor \"x\" has no transition B");
}

#[test]
fn bad_observations_are_errors() {
    let model = ModelBuilder::new()
        .factor("x", 2, 1)
        .likelihood("m", 2, &["x"], vec![0.9, 0.2, 0.1, 0.8])
        .transition("x", &["x"], vec![1.0, 0.0, 0.0, 1.0])
        .build()
        .unwrap();
    let agent = Agent::new(model, AgentOptions::new(vec![Policy::one_step(vec![0])])).unwrap();
    let d = agent.initial_beliefs();
    assert!(agent.infer_states(&[2], &d).unwrap_err().to_string().contains("\"m\""));
    assert!(agent.infer_states(&[0, 1], &d).is_err());
    for bad in [f64::NAN, -0.1, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(agent.infer_states(&[0], &Beliefs::new(vec![vec![1.0, bad]])).is_err(), "{bad}");
        assert!(agent.predict(&Beliefs::new(vec![vec![bad, 1.0]]), &[0]).is_err(), "{bad}");
    }
    // -0.0 is a belief of 0.
    assert!(agent.infer_states(&[0], &Beliefs::new(vec![vec![-0.0, 1.0]])).is_ok());
    assert!(Agent::new(agent.model().clone(), AgentOptions::new(vec![Policy::one_step(vec![1])])).is_err());
}

mod known_differences {
    use uee_aif::{Agent, AgentOptions, InferenceOptions, ModelBuilder, ModelError, Policy};

    fn one_factor() -> uee_aif::Model {
        ModelBuilder::new()
            .factor("s", 3, 1)
            .likelihood("o", 2, &["s"], vec![0.9, 0.5, 0.2, 0.1, 0.5, 0.8])
            .transition("s", &["s"], vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])
            .initial("s", vec![0.2, 0.3, 0.5])
            .build()
            .unwrap()
    }

    #[test]
    fn one_factor_is_solved_in_closed_form_whatever_num_iter_and_tolerance() {
        // pymdp: softmax(ln A[o] + ln D), even with num_iter = 0 or dF_tol >= 1.
        let bayes: Vec<f64> = {
            let w = [0.9 * 0.2, 0.5 * 0.3, 0.2 * 0.5];
            let t: f64 = w.iter().sum();
            w.iter().map(|x| x / t).collect()
        };
        for inference in [
            InferenceOptions { num_iter: 0, tolerance: 0.001 },
            InferenceOptions { num_iter: 10, tolerance: 5.0 },
            InferenceOptions::default(),
        ] {
            let options = AgentOptions { inference, ..AgentOptions::new(vec![Policy::one_step(vec![0])]) };
            let agent = Agent::new(one_factor(), options).unwrap();
            let q = agent.infer_states(&[0], &agent.initial_beliefs()).unwrap();
            for (a, b) in q[0].iter().zip(&bayes) {
                assert!((a - b).abs() < 1e-12, "{inference:?}: {:?} against {bayes:?}", q[0].to_vec());
            }
        }
    }

    #[test]
    fn a_modality_on_no_factor_is_a_model_error_and_allclose_columns_are_accepted() {
        let e = ModelBuilder::new()
            .factor("s", 2, 1)
            .likelihood("o", 2, &[], vec![0.5, 0.5])
            .transition("s", &["s"], vec![1.0, 0.0, 0.0, 1.0])
            .build()
            .unwrap_err();
        assert!(matches!(e, ModelError::Invalid { .. }), "{e}");
        assert!(e.to_string().contains("depends on no factor"), "{e}");
        // Within numpy's allclose (1e-5 relative), as pymdp accepts; beyond it, refused.
        let with = |d: f64| {
            ModelBuilder::new()
                .factor("s", 2, 1)
                .likelihood("o", 2, &["s"], vec![0.5 + d, 0.5, 0.5, 0.5])
                .transition("s", &["s"], vec![1.0, 0.0, 0.0, 1.0])
                .build()
        };
        assert!(with(5e-6).is_ok());
        assert!(with(5e-5).is_err());
    }
}

#[test]
fn dependencies_by_index_build_the_same_model_and_a_bad_index_is_named() {
    use uee_aif::{ModelBuilder, ModelError};
    let a = vec![0.9, 0.2, 0.4, 0.7, 0.1, 0.8, 0.6, 0.3];
    let b0 = vec![1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0];
    let b1 = vec![0.5, 0.5, 0.5, 0.5];
    let by_name = ModelBuilder::new()
        .factor("x", 2, 2)
        .factor("y", 2, 1)
        .likelihood("o", 2, &["x", "y"], a.clone())
        .transition("x", &["x"], b0.clone())
        .transition("y", &["y"], b1.clone())
        .build()
        .unwrap();
    let by_index = ModelBuilder::new()
        .factor("x", 2, 2)
        .factor("y", 2, 1)
        .likelihood_indexed("o", 2, &[0, 1], a.clone())
        .transition_indexed(0, &[0], b0.clone())
        .transition_indexed(1, &[1], b1.clone())
        .build()
        .unwrap();
    assert_eq!(by_name, by_index);
    let e = ModelBuilder::new()
        .factor("x", 2, 2)
        .likelihood_indexed("o", 2, &[3], vec![0.5; 2])
        .transition_indexed(0, &[0], b0)
        .build()
        .unwrap_err();
    assert!(matches!(&e, ModelError::UnknownFactor(name, _) if name == "#3"), "{e}");
}

proptest! {
    /// `set_likelihoods` makes the agent a new agent over the new A (and pA) would be: the same
    /// posteriors, G and q_pi to the bit, with and without the parameter information gain; a
    /// bad A changes nothing.
    #[test]
    fn replacing_a_is_building_the_agent_again(
        s in spec(),
        w in prop::collection::vec(0.05f64..1.0, 48),
        novelty in any::<bool>(),
    ) {
        // The same model but for A, made from `w`.
        let new_a = |a: &[f64], outcomes: usize| stochastic(&w[..a.len()], outcomes);
        let t = Spec { a0: new_a(&s.a0, s.outcomes[0]), a1: new_a(&s.a1, s.outcomes[1]), ..s.clone() };
        let (before, after) = (build(&s), build(&t));
        let policies: Vec<Policy> = (0..2).flat_map(|a| (0..2).map(move |b| Policy::one_step(vec![a, b]))).collect();
        let counts = |m: &Model| m.modalities.iter().map(|x| x.likelihood.iter().map(|p| 3.0 * p).collect()).collect::<Vec<Vec<f64>>>();
        let options = |m: &Model| AgentOptions {
            use_param_info_gain: novelty,
            pa: novelty.then(|| counts(m)),
            ..AgentOptions::new(policies.clone())
        };
        let mut replaced = Agent::new(before.clone(), options(&before)).unwrap();
        // Used before the change, so that its tables exist and must be made again.
        let prior = replaced.initial_beliefs();
        replaced.infer_policies(&replaced.infer_states(&[0, 1], &prior).unwrap()).unwrap();
        let a: Vec<Vec<f64>> = after.modalities.iter().map(|m| m.likelihood.clone()).collect();
        let pa = counts(&after);
        let mut bad = a.clone();
        bad[1][0] += 0.5;
        let unchanged = replaced.clone();
        prop_assert!(replaced.set_likelihoods(&[0, 1], &bad, Some(&pa)).is_err());
        prop_assert_eq!(replaced.model(), unchanged.model());
        replaced.set_likelihoods(&[0, 1], &a, Some(&pa)).unwrap();
        let fresh = Agent::new(after.clone(), options(&after)).unwrap();
        prop_assert_eq!(replaced.model(), fresh.model());
        for obs in [[0usize, 0], [1, 1], [0, 1]] {
            let q = replaced.infer_states(&obs, &prior).unwrap();
            let q_fresh = fresh.infer_states(&obs, &prior).unwrap();
            prop_assert_eq!(&q, &q_fresh);
            let (e, e_fresh) = (replaced.infer_policies(&q).unwrap(), fresh.infer_policies(&q).unwrap());
            prop_assert_eq!(e.g, e_fresh.g);
            prop_assert_eq!(e.q_pi, e_fresh.q_pi);
        }
    }
}
