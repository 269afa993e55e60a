//! Every case of NumPy's own output (`tests/golden/numpy_rng.json`) reproduced exactly.

use serde_json::Value;
use uee_rng::{Cdf, EntropyInt, Generator, SeedSequence};

fn golden() -> Value {
    serde_json::from_str(include_str!("../../../tests/golden/numpy_rng.json")).expect("golden json parses")
}

fn cases(kind: &str) -> Vec<Value> {
    let all = golden()["cases"].as_array().unwrap().clone();
    let picked: Vec<Value> = all.into_iter().filter(|c| c["kind"] == kind).collect();
    assert!(!picked.is_empty(), "no golden case of kind {kind}");
    picked
}

fn entropy_u64(case: &Value) -> Vec<u64> {
    case["entropy"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn parse_u64(v: &Value) -> u64 {
    v.as_str().unwrap().parse().unwrap()
}

#[test]
fn seed_sequence_pool_state_and_raw_outputs() {
    for case in cases("seed") {
        let entropy: Vec<EntropyInt> = case["entropy"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| EntropyInt::parse_decimal(v.as_str().unwrap()).unwrap())
            .collect();
        let seq = SeedSequence::new(&entropy);
        let pool: Vec<u32> = case["pool"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap() as u32).collect();
        assert_eq!(seq.pool().to_vec(), pool, "pool for {}", case["entropy"]);
        let state: Vec<u64> = case["generate_state_u64"].as_array().unwrap().iter().map(parse_u64).collect();
        assert_eq!(seq.generate_state_u64(4), state, "state for {}", case["entropy"]);
        let mut rng = Generator::from_seed_sequence(&seq);
        for (k, want) in case["next_u64"].as_array().unwrap().iter().map(parse_u64).enumerate() {
            assert_eq!(rng.next_raw_u64(), want, "next_u64 #{k} for {}", case["entropy"]);
        }
    }
}

#[test]
fn big_entropy_integers_split_into_words() {
    assert_eq!(EntropyInt::parse_decimal("0").unwrap().words(), &[0]);
    assert_eq!(EntropyInt::parse_decimal("4294967301").unwrap().words(), &[5, 1]);
    let big = EntropyInt::parse_decimal("340282366920938463463374607431768211457").unwrap(); // 2^128 + 1
    assert_eq!(big.words(), &[1, 0, 0, 0, 1]);
    assert_eq!(EntropyInt::from(u128::MAX).words(), &[u32::MAX; 4]);
    assert!(EntropyInt::parse_decimal("-3").is_err());
    assert!(EntropyInt::parse_decimal("").is_err());
}

#[test]
fn random_and_uniform() {
    for case in cases("random") {
        let mut rng = Generator::from_entropy(&entropy_u64(&case));
        for want in floats(&case["values"]) {
            assert_eq!(rng.random().to_bits(), want.to_bits());
        }
    }
    for case in cases("uniform") {
        let mut rng = Generator::from_entropy(&entropy_u64(&case));
        let (lo, hi) = (case["low"].as_f64().unwrap(), case["high"].as_f64().unwrap());
        for want in floats(&case["values"]) {
            assert_eq!(rng.uniform(lo, hi).to_bits(), want.to_bits());
        }
    }
}

#[test]
fn integers_with_the_persistent_32_bit_buffer() {
    for case in cases("integers") {
        let mut rng = Generator::from_entropy(&entropy_u64(&case));
        let high = case["high"].as_i64().unwrap();
        for (k, want) in case["values"].as_array().unwrap().iter().enumerate() {
            assert_eq!(rng.integers(high).unwrap(), want.as_i64().unwrap(), "high {high} draw {k}");
        }
    }
    for case in cases("integers_then_choice") {
        let mut rng = Generator::from_entropy(&entropy_u64(&case));
        let first = rng.integers(case["integers_high"].as_i64().unwrap()).unwrap();
        assert_eq!(first, case["first"].as_i64().unwrap());
        let of: Vec<i64> = case["choice_of"].as_array().unwrap().iter().map(|v| v.as_i64().unwrap()).collect();
        assert_eq!(*rng.choice(&of).unwrap(), case["second"].as_i64().unwrap(), "{}", case["entropy"]);
    }
}

#[test]
fn choice_with_probabilities() {
    for case in cases("choice_p") {
        let mut rng = Generator::from_entropy(&entropy_u64(&case));
        let p = floats(&case["p"]);
        for want in case["values"].as_array().unwrap() {
            assert_eq!(rng.choice_p(&p).unwrap() as u64, want.as_u64().unwrap(), "p = {p:?}");
        }
    }
}

/// The same numpy draws from a cumulative distribution made once ([`Cdf`]) as from `p`.
#[test]
fn choice_from_a_kept_cdf_draws_as_numpy() {
    let mut compared = 0;
    for case in cases("choice_p") {
        let p = floats(&case["p"]);
        let want = case["values"].as_array().unwrap();
        let mut rng = Generator::from_entropy(&entropy_u64(&case));
        let draws: Vec<u64> = match p.len() {
            2 => (0..want.len()).map(|_| rng.choice_cdf(&Cdf::new(&[p[0], p[1]]).unwrap()) as u64).collect(),
            3 => {
                let cdf = Cdf::new(&[p[0], p[1], p[2]]).unwrap();
                (0..want.len()).map(|_| rng.choice_cdf(&cdf) as u64).collect()
            }
            _ => continue,
        };
        assert_eq!(draws, want.iter().map(|v| v.as_u64().unwrap()).collect::<Vec<_>>(), "p = {p:?}");
        compared += 1;
    }
    assert!(compared > 0, "no golden case of 2 or 3 outcomes");
}

#[test]
fn beta_gamma_normal_exponential() {
    for case in cases("beta") {
        let mut rng = Generator::from_entropy(&entropy_u64(&case));
        let (a, b) = (case["a"].as_f64().unwrap(), case["b"].as_f64().unwrap());
        for (k, want) in floats(&case["values"]).into_iter().enumerate() {
            assert_eq!(rng.beta(a, b).unwrap().to_bits(), want.to_bits(), "beta({a}, {b}) #{k}");
        }
    }
    for case in cases("standard_gamma") {
        let mut rng = Generator::from_entropy(&entropy_u64(&case));
        let shape = case["shape"].as_f64().unwrap();
        for (k, want) in floats(&case["values"]).into_iter().enumerate() {
            assert_eq!(rng.standard_gamma(shape).unwrap().to_bits(), want.to_bits(), "gamma({shape}) #{k}");
        }
    }
    for case in cases("standard_normal") {
        let mut rng = Generator::from_entropy(&entropy_u64(&case));
        for (k, want) in floats(&case["values"]).into_iter().enumerate() {
            assert_eq!(rng.standard_normal().to_bits(), want.to_bits(), "normal #{k}");
        }
    }
    for case in cases("standard_exponential") {
        let mut rng = Generator::from_entropy(&entropy_u64(&case));
        for (k, want) in floats(&case["values"]).into_iter().enumerate() {
            assert_eq!(rng.standard_exponential().to_bits(), want.to_bits(), "exponential #{k}");
        }
    }
}

#[test]
fn invalid_arguments_are_errors_not_panics() {
    let mut rng = Generator::from_entropy(&[1]);
    assert!(rng.integers(0).is_err());
    assert!(rng.integers(-4).is_err());
    assert!(rng.choice::<u8>(&[]).is_err());
    assert!(rng.choice_p(&[]).is_err());
    assert!(rng.choice_p(&[0.5, -0.1, 0.6]).is_err());
    assert!(rng.choice_p(&[0.5, 0.6]).is_err());
    assert!(rng.choice_p(&[f64::NAN, 1.0]).is_err());
    assert!(rng.beta(0.0, 1.0).is_err());
    assert!(rng.beta(1.0, -2.0).is_err());
    assert!(rng.standard_gamma(-1.0).is_err());
    // Within NumPy's tolerance of sqrt(eps) the sum is accepted.
    assert!(rng.choice_p(&[0.5, 0.5 + 1e-9]).is_ok());
}

#[test]
fn rand_core_interface_shares_the_numpy_buffer() {
    use rand_core::Rng;
    let mut a = Generator::from_entropy(&[2026, 5]);
    let mut b = a.clone();
    let raw = b.next_raw_u64();
    assert_eq!(Rng::next_u32(&mut a), raw as u32);
    assert_eq!(Rng::next_u32(&mut a), (raw >> 32) as u32);
    assert_eq!(Rng::next_u64(&mut a), b.next_raw_u64());
}
