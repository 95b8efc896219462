//! Gaussian elimination with partial pivoting for the small dense systems of forward dynamics.

use crate::scalar::Real;

/// Solve `a x = b` in place (Gaussian elimination with partial pivoting on the values).
pub fn solve_dense<T: Real>(a: &mut [Vec<T>], b: &mut [T]) {
    let n = b.len();
    for col in 0..n {
        let mut piv = col;
        for r in col + 1..n {
            if a[r][col].re().abs() > a[piv][col].re().abs() {
                piv = r;
            }
        }
        a.swap(col, piv);
        b.swap(col, piv);
        let inv = a[col][col].recip();
        for r in col + 1..n {
            let f = a[r][col] * inv;
            if f.re() == 0.0 {
                continue;
            }
            for c in col..n {
                let v = a[col][c];
                a[r][c] -= f * v;
            }
            let v = b[col];
            b[r] -= f * v;
        }
    }
    for col in (0..n).rev() {
        let mut s = b[col];
        for c in col + 1..n {
            s -= a[col][c] * b[c];
        }
        b[col] = s / a[col][col];
    }
}
