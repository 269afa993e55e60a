//! `uee._uee.Snapshot`: what `uee.Agent`'s model attributes held when they were last pushed to
//! the engine, compared byte for byte at each call. A script may edit an array in place
//! (`agent.C[1][0] = 3`), as pymdp's demos do, and the edit must reach the engine; comparing in
//! Rust costs a memcmp where building Python bytes of every array cost most of a call.

use numpy::{PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};

/// One member as compared: nothing, or an array's kind, shape and bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Part {
    Nothing,
    Group(usize),
    Array { dtype: (u8, usize), shape: Vec<usize>, bytes: Vec<u8> },
}

/// The attributes as they stood at the last [`Snapshot::changed`].
#[pyclass(module = "uee._uee")]
#[derive(Default)]
pub struct Snapshot {
    parts: Vec<Part>,
}

/// A C-contiguous array's bytes (its items of `itemsize` bytes), borrowed; `None` for another
/// layout.
fn contiguous_bytes<'a>(a: &'a Bound<'_, PyUntypedArray>, itemsize: usize) -> Option<&'a [u8]> {
    if !a.is_c_contiguous() {
        return None;
    }
    let n = a.len() * itemsize;
    if n == 0 {
        return Some(&[]);
    }
    // SAFETY: the array is C-contiguous with `n` bytes of data, alive while `a` is borrowed, and
    // the GIL is held (no Python code runs while the slice is read).
    unsafe { Some(std::slice::from_raw_parts((*a.as_array_ptr()).fields.data as *const u8, n)) }
}

/// Puts `part` at slot `at` (noting whether it differs from what was there) and moves on.
fn put(part: Part, at: &mut usize, parts: &mut Vec<Part>, same: &mut bool) {
    match parts.get_mut(*at) {
        Some(old) if *old == part => {}
        Some(old) => {
            *same = false;
            *old = part;
        }
        None => {
            *same = false;
            parts.push(part);
        }
    }
    *at += 1;
}

/// What [`visit`] needs of NumPy: the object dtype's number.
struct Kinds {
    object: std::ffi::c_int,
}

/// Visits `x`: None, an array (an object array's members each), or a list or tuple of members.
fn visit(x: &Bound<'_, PyAny>, kinds: &Kinds, at: &mut usize, parts: &mut Vec<Part>, same: &mut bool) -> PyResult<()> {
    if x.is_none() {
        put(Part::Nothing, at, parts, same);
        return Ok(());
    }
    if let Ok(a) = x.cast::<PyUntypedArray>() {
        let dtype = a.dtype();
        if dtype.num() == kinds.object {
            if let Ok(members) = a.cast::<numpy::PyArray1<Py<PyAny>>>() {
                // SAFETY: read with the GIL held, each member taken (a new reference) before any
                // is visited, so no Python code runs while the slice is read. Unchecked: the
                // borrow tracker's bookkeeping costs more than the comparison.
                if let Ok(slice) = unsafe { members.as_slice() } {
                    let members: Vec<Bound<'_, PyAny>> = slice.iter().map(|m| m.bind(x.py()).clone()).collect();
                    put(Part::Group(members.len()), at, parts, same);
                    for m in &members {
                        visit(m, kinds, at, parts, same)?;
                    }
                    return Ok(());
                }
            }
            let members = a.call_method0("tolist")?;
            let members = members.cast::<PyList>()?;
            put(Part::Group(members.len()), at, parts, same);
            for m in members.iter() {
                visit(&m, kinds, at, parts, same)?;
            }
            return Ok(());
        }
        let key = (dtype.char(), dtype.itemsize());
        // Compared in place while it matches; copied only when it changed.
        if let (Some(Part::Array { dtype: d, shape: s, bytes: b }), Some(now)) =
            (parts.get(*at), contiguous_bytes(a, key.1))
        {
            if *d == key && s.as_slice() == a.shape() && b.as_slice() == now {
                *at += 1;
                return Ok(());
            }
        }
        let bytes = match contiguous_bytes(a, key.1) {
            Some(b) => b.to_vec(),
            None => a.call_method0("tobytes")?.extract::<Vec<u8>>()?,
        };
        put(Part::Array { dtype: key, shape: a.shape().to_vec(), bytes }, at, parts, same);
        return Ok(());
    }
    if let Ok(list) = x.cast::<PyList>() {
        put(Part::Group(list.len()), at, parts, same);
        for m in list.iter() {
            visit(&m, kinds, at, parts, same)?;
        }
        return Ok(());
    }
    if let Ok(tuple) = x.cast::<PyTuple>() {
        put(Part::Group(tuple.len()), at, parts, same);
        for m in tuple.iter() {
            visit(&m, kinds, at, parts, same)?;
        }
        return Ok(());
    }
    // Anything else (a number, a nested sequence) as NumPy would make it an array.
    let array = x.py().import("numpy")?.call_method1("asarray", (x,))?;
    visit(&array, kinds, at, parts, same)
}

#[pymethods]
impl Snapshot {
    #[new]
    fn new() -> Self {
        Self::default()
    }

    /// Whether `groups` differ from what they were at the last call (the first call: true),
    /// remembering them as they are now.
    #[pyo3(signature = (*groups))]
    fn changed(&mut self, groups: &Bound<'_, PyTuple>) -> PyResult<bool> {
        let (mut at, mut same) = (0usize, true);
        let kinds = Kinds { object: numpy::npyffi::NPY_TYPES::NPY_OBJECT as std::ffi::c_int };
        for g in groups.iter() {
            visit(&g, &kinds, &mut at, &mut self.parts, &mut same)?;
        }
        if at != self.parts.len() {
            self.parts.truncate(at);
            same = false;
        }
        Ok(!same)
    }
}
