//! Clarabel's packing of a symmetric matrix into a vector (`PSDTriangleConeT`): the upper
//! triangle, column by column, off-diagonal entries times sqrt(2):
//! `svec(S) = [S11, sqrt2 S12, S22, sqrt2 S13, sqrt2 S23, S33, ...]`, so that
//! `<svec X, svec Y> = tr(X Y)`. Index of `(i, j)`, `i <= j`: `j (j + 1) / 2 + i`.

use nalgebra::DMatrix;

/// Length of `svec` of an n x n matrix.
pub fn svec_len(n: usize) -> usize {
    n * (n + 1) / 2
}

/// Position of entry `(i, j)` (either order) in `svec`.
pub fn svec_index(i: usize, j: usize) -> usize {
    let (i, j) = if i <= j { (i, j) } else { (j, i) };
    j * (j + 1) / 2 + i
}

/// The factor applied to entry `(i, j)`: 1 on the diagonal, sqrt(2) off it.
pub fn svec_scale(i: usize, j: usize) -> f64 {
    if i == j {
        1.0
    } else {
        std::f64::consts::SQRT_2
    }
}

/// `svec` of the symmetric part of `m` (the upper triangle is read; `m` should be symmetric).
pub fn svec(m: &DMatrix<f64>) -> Vec<f64> {
    let n = m.nrows();
    let mut v = vec![0.0; svec_len(n)];
    for j in 0..n {
        for i in 0..=j {
            v[svec_index(i, j)] = m[(i, j)] * svec_scale(i, j);
        }
    }
    v
}

/// The symmetric matrix packed in `v` (inverse of [`svec`]); `None` if the length is not
/// triangular.
pub fn smat(v: &[f64]) -> Option<DMatrix<f64>> {
    let mut n = 0;
    while svec_len(n) < v.len() {
        n += 1;
    }
    if svec_len(n) != v.len() {
        return None;
    }
    Some(DMatrix::from_fn(n, n, |i, j| {
        v[svec_index(i, j)] / svec_scale(i, j)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tolerance for round-trips through sqrt(2): a few ulps of values of order 10.
    const TOL: f64 = 1e-13;

    fn sym(n: usize, seed: u64) -> DMatrix<f64> {
        let mut rng = crate::rng::Rng::new(seed, 0);
        let m = DMatrix::from_fn(n, n, |_, _| rng.range(-3.0, 3.0));
        (&m + m.transpose()) * 0.5
    }

    #[test]
    fn layout_is_upper_triangle_by_columns() {
        let m = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 4.0, 2.0, 3.0, 5.0, 4.0, 5.0, 6.0]);
        let s2 = std::f64::consts::SQRT_2;
        let want = [1.0, 2.0 * s2, 3.0, 4.0 * s2, 5.0 * s2, 6.0];
        let got = svec(&m);
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < TOL);
        }
        assert_eq!(svec_index(1, 2), 4);
        assert_eq!(svec_index(2, 1), 4);
    }

    #[test]
    fn round_trip_and_inner_product() {
        for n in 1..7 {
            let (x, y) = (sym(n, n as u64), sym(n, 100 + n as u64));
            let back = smat(&svec(&x)).unwrap();
            assert!((&back - &x).amax() < TOL);
            let ip: f64 = svec(&x).iter().zip(svec(&y)).map(|(a, b)| a * b).sum();
            let tr = (&x * &y).trace();
            assert!(
                (ip - tr).abs() < TOL * (1.0 + tr.abs()),
                "n={n}: {ip} vs {tr}"
            );
        }
        assert!(smat(&[1.0, 2.0]).is_none());
    }
}
