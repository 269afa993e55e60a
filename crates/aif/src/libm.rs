//! `exp` and `ln` as the C library computes them, bit for bit (the values pymdp's NumPy gets from
//! it), without glibc's error-reporting wrapper where glibc allows.
//!
//! On glibc, `exp` and `log` are wrappers: they call the library's own implementation, then set
//! `errno` on overflow or underflow and return its value unchanged. That implementation is also
//! exported as `__exp_finite` and `__log_finite` (glibc 2.15; compatibility symbols since 2.31,
//! kept for old binaries). Called there directly, the value is the same bits and the wrapper's
//! call and checks are saved (the `exp` wrapper was 3.5-4.2 % of `uee reproduce`'s samples,
//! beside 7.7 % in `exp` itself). Elsewhere, or if the symbols cannot be found, these are
//! `f64::exp` and `f64::ln`.

use std::sync::LazyLock;

type Unary = unsafe extern "C" fn(f64) -> f64;

struct Entries {
    exp: Unary,
    ln: Unary,
}

extern "C" fn std_exp(x: f64) -> f64 {
    x.exp()
}

extern "C" fn std_ln(x: f64) -> f64 {
    x.ln()
}

static ENTRIES: LazyLock<Entries> = LazyLock::new(|| {
    let [exp, ln] = unwrapped([c"__exp_finite", c"__log_finite"]);
    Entries { exp: exp.unwrap_or(std_exp), ln: ln.unwrap_or(std_ln) }
});

/// glibc's implementations behind the wrappers `names` names, from the libm already loaded.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn unwrapped<const N: usize>(names: [&std::ffi::CStr; N]) -> [Option<Unary>; N] {
    // SAFETY: dlopen with RTLD_NOLOAD only looks up a library already loaded (the standard
    // library links libm, so it stays loaded after dlclose gives back this handle's reference);
    // dlvsym returns the address of the named function of that version or null. Both symbols
    // are `double f(double)` in every glibc that has them.
    unsafe {
        let lib = libc::dlopen(c"libm.so.6".as_ptr(), libc::RTLD_NOW | libc::RTLD_NOLOAD);
        if lib.is_null() {
            return [None; N];
        }
        let found = names.map(|name| {
            let f = libc::dlvsym(lib, name.as_ptr(), c"GLIBC_2.15".as_ptr());
            (!f.is_null()).then(|| std::mem::transmute::<*mut libc::c_void, Unary>(f))
        });
        libc::dlclose(lib);
        found
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn unwrapped<const N: usize>(_: [&std::ffi::CStr; N]) -> [Option<Unary>; N] {
    [None; N]
}

/// `x.exp()`, the same bits.
#[inline]
pub fn exp(x: f64) -> f64 {
    // SAFETY: a `double f(double)` of the C library, or one of ours.
    unsafe { (ENTRIES.exp)(x) }
}

/// `x.ln()`, the same bits.
#[inline]
pub fn ln(x: f64) -> f64 {
    // SAFETY: as for `exp`.
    unsafe { (ENTRIES.ln)(x) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_entry_points_give_the_standard_library_s_bits() {
        #[cfg(all(target_os = "linux", target_env = "gnu"))]
        assert!(unwrapped([c"__exp_finite", c"__log_finite"]).iter().all(Option::is_some), "glibc's entry points");
        let special = [0.0, -0.0, 1.0, -1.0, 709.78, 709.79, -745.1, -745.2, 1e-310, f64::MIN_POSITIVE, f64::MAX];
        let special = special.into_iter().chain([f64::INFINITY, f64::NEG_INFINITY, f64::NAN, -36.841_361_487_904_734]);
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let random = std::iter::repeat_with(move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        });
        // Any bit pattern, and the range the sweeps use.
        let xs = special
            .chain(random.take(200_000).map(f64::from_bits))
            .chain(random.skip(200_000).take(200_000).map(|r| (r >> 11) as f64 * 2f64.powi(-53) * 80.0 - 60.0));
        for x in xs {
            assert_eq!(exp(x).to_bits(), x.exp().to_bits(), "exp({x:e})");
            assert_eq!(ln(x).to_bits(), x.ln().to_bits(), "ln({x:e})");
        }
    }
}
