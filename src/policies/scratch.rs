//! Per-thread scratch buffers, so `prob`, `sample` and `grad_log_prob` (which take `&self`)
//! compute features and activations without allocating on every call.

use std::cell::RefCell;

thread_local! {
    static SCRATCH: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

/// Runs `f` on a buffer of `len` values left over from earlier calls (stale, not zeroed): the
/// caller writes before it reads. A nested call gets a fresh allocation.
#[inline]
pub(crate) fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [f64]) -> R) -> R {
    SCRATCH.with(|cell| match cell.try_borrow_mut() {
        Ok(mut buf) => {
            if buf.len() < len {
                buf.resize(len, 0.0);
            }
            f(&mut buf[..len])
        }
        Err(_) => f(&mut vec![0.0; len]),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_calls_get_their_own_buffer() {
        let total = with_scratch(3, |a| {
            a.fill(1.0);
            let inner = with_scratch(2, |b| {
                b.fill(5.0);
                b.iter().sum::<f64>()
            });
            a.iter().sum::<f64>() + inner
        });
        assert_eq!(total, 13.0);
        assert_eq!(with_scratch(4, |a| a.len()), 4);
    }
}
