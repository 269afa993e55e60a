//! NumPy's non-uniform distributions (`numpy/random/src/distributions/distributions.c`):
//! the ziggurat normal and exponential (Marsaglia and Tsang's ziggurat in NumPy's 53-bit variant),
//! Marsaglia-Tsang gamma, and Johnk's or the gamma-ratio beta, as SPEC section 7 states them.

use crate::generator::Generator;
use crate::ziggurat_tables::{
    FE_DOUBLE, FI_DOUBLE, KE_DOUBLE, KI_DOUBLE, WE_DOUBLE, WI_DOUBLE, ZIGGURAT_EXP_R, ZIGGURAT_NOR_INV_R,
    ZIGGURAT_NOR_R,
};
use crate::RandomError;

impl Generator {
    /// `standard_normal()`: NumPy's ziggurat (`random_standard_normal`).
    pub fn standard_normal(&mut self) -> f64 {
        loop {
            let mut r = self.next_raw_u64();
            let idx = (r & 0xff) as usize;
            r >>= 8;
            let sign = r & 0x1;
            let rabs = (r >> 1) & 0x000f_ffff_ffff_ffff;
            let mut x = rabs as f64 * WI_DOUBLE[idx];
            if sign & 0x1 == 1 {
                x = -x;
            }
            if rabs < KI_DOUBLE[idx] {
                return x;
            }
            if idx == 0 {
                loop {
                    // 1 - U avoids log(0) (numpy GH 13361).
                    let xx = -ZIGGURAT_NOR_INV_R * (-self.random()).ln_1p();
                    let yy = -(-self.random()).ln_1p();
                    if yy + yy > xx * xx {
                        return if (rabs >> 8) & 0x1 == 1 { -(ZIGGURAT_NOR_R + xx) } else { ZIGGURAT_NOR_R + xx };
                    }
                }
            } else if (FI_DOUBLE[idx - 1] - FI_DOUBLE[idx]) * self.random() + FI_DOUBLE[idx] < (-0.5 * x * x).exp() {
                return x;
            }
        }
    }

    /// `standard_exponential()`: NumPy's ziggurat (`random_standard_exponential`).
    pub fn standard_exponential(&mut self) -> f64 {
        loop {
            let mut ri = self.next_raw_u64();
            ri >>= 3;
            let idx = (ri & 0xff) as usize;
            ri >>= 8;
            let x = ri as f64 * WE_DOUBLE[idx];
            if ri < KE_DOUBLE[idx] {
                return x;
            }
            if idx == 0 {
                return ZIGGURAT_EXP_R - (-self.random()).ln_1p();
            }
            if (FE_DOUBLE[idx - 1] - FE_DOUBLE[idx]) * self.random() + FE_DOUBLE[idx] < (-x).exp() {
                return x;
            }
            // else: start over, as numpy's tail call does.
        }
    }

    /// `standard_gamma(shape)`: the exponential for shape 1, Marsaglia-Tsang for shape > 1, and
    /// NumPy's rejection method (after Ahrens-Dieter) for shape < 1.
    pub fn standard_gamma(&mut self, shape: f64) -> Result<f64, RandomError> {
        if shape.is_nan() || shape < 0.0 {
            return Err(RandomError::NonPositive { name: "shape", value: shape });
        }
        Ok(self.standard_gamma_unchecked(shape))
    }

    fn standard_gamma_unchecked(&mut self, shape: f64) -> f64 {
        if shape == 1.0 {
            self.standard_exponential()
        } else if shape == 0.0 {
            0.0
        } else if shape < 1.0 {
            loop {
                let u = self.random();
                let v = self.standard_exponential();
                if u <= 1.0 - shape {
                    let x = u.powf(1.0 / shape);
                    if x <= v {
                        return x;
                    }
                } else {
                    let y = -((1.0 - u) / shape).ln();
                    let x = (1.0 - shape + shape * y).powf(1.0 / shape);
                    if x <= v + y {
                        return x;
                    }
                }
            }
        } else {
            let b = shape - 1.0 / 3.0;
            let c = 1.0 / (9.0 * b).sqrt();
            loop {
                let (x, mut v);
                loop {
                    let xn = self.standard_normal();
                    let vn = 1.0 + c * xn;
                    if vn > 0.0 {
                        x = xn;
                        v = vn;
                        break;
                    }
                }
                v = v * v * v;
                let u = self.random();
                if u < 1.0 - 0.0331 * (x * x) * (x * x) {
                    return b * v;
                }
                if u.ln() < 0.5 * x * x + b * (1.0 - v + v.ln()) {
                    return b * v;
                }
            }
        }
    }

    /// `beta(a, b)`: Johnk's method when both are at most 1, else `X / (X + Y)` of two gammas.
    pub fn beta(&mut self, a: f64, b: f64) -> Result<f64, RandomError> {
        if a.is_nan() || a <= 0.0 {
            return Err(RandomError::NonPositive { name: "a", value: a });
        }
        if b.is_nan() || b <= 0.0 {
            return Err(RandomError::NonPositive { name: "b", value: b });
        }
        if a <= 1.0 && b <= 1.0 {
            loop {
                let u = self.random();
                let v = self.random();
                let x = u.powf(1.0 / a);
                let y = v.powf(1.0 / b);
                let xpy = x + y;
                if xpy <= 1.0 && u + v > 0.0 {
                    if xpy > 0.0 {
                        return Ok(x / xpy);
                    }
                    let mut log_x = u.ln() / a;
                    let mut log_y = v.ln() / b;
                    let log_m = if log_x > log_y { log_x } else { log_y };
                    log_x -= log_m;
                    log_y -= log_m;
                    return Ok((log_x - (log_x.exp() + log_y.exp()).ln()).exp());
                }
            }
        }
        let ga = self.standard_gamma_unchecked(a);
        let gb = self.standard_gamma_unchecked(b);
        Ok(ga / (ga + gb))
    }
}
