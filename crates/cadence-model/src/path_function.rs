//! OpenSim's `FunctionBasedPath`: a muscle path whose length is a function of a few coordinates
//! (Moco's polynomial fits of geometry paths, `MultivariatePolynomialFunction`), with moment arms
//! `-dL/dq` and lengthening speed `dL/dq . qdot` from the same function, and no geometry: its
//! tension acts on the coordinates only, not as forces on bodies.

use crate::scalar::Real;

/// `sum_k c_k prod_i x_i^(e_ki)` over every exponent tuple with total degree at most `order`,
/// in OpenSim's coefficient order: ascending powers with the last variable's changing fastest
/// (for two variables and order 2: `1, y, y^2, x, x y, x^2`).
#[derive(Clone, Debug, PartialEq)]
pub struct MultivariatePolynomial {
    pub dimension: usize,
    pub order: u32,
    pub coefficients: Vec<f64>,
    exponents: Vec<Vec<u32>>,
}

fn exponents(dimension: usize, order: u32) -> Vec<Vec<u32>> {
    fn rec(d: usize, left: u32, prefix: &mut Vec<u32>, out: &mut Vec<Vec<u32>>) {
        if d == 0 {
            out.push(prefix.clone());
            return;
        }
        for e in 0..=left {
            prefix.push(e);
            rec(d - 1, left - e, prefix, out);
            prefix.pop();
        }
    }
    let mut out = vec![];
    rec(dimension, order, &mut vec![], &mut out);
    out
}

impl MultivariatePolynomial {
    pub fn new(dimension: usize, order: u32, coefficients: Vec<f64>) -> Result<Self, String> {
        if dimension == 0 || dimension > 6 || order > 10 {
            return Err(format!("a polynomial of dimension {dimension} and order {order} is not supported (dimension 1..6, order 0..10)"));
        }
        let exponents = exponents(dimension, order);
        if exponents.len() != coefficients.len() {
            return Err(format!("dimension {dimension} and order {order} need {} coefficients, found {}", exponents.len(), coefficients.len()));
        }
        Ok(MultivariatePolynomial { dimension, order, coefficients, exponents })
    }

    /// Value and gradient at `x`.
    pub fn eval<T: Real>(&self, x: &[T]) -> (T, Vec<T>) {
        let d = self.dimension;
        // Powers x_i^0 .. x_i^order.
        let powers: Vec<Vec<T>> = x
            .iter()
            .map(|&xi| {
                let mut p = vec![T::one()];
                for k in 1..=self.order as usize {
                    let last = p[k - 1];
                    p.push(last * xi);
                }
                p
            })
            .collect();
        let mut value = T::zero();
        let mut grad = vec![T::zero(); d];
        for (c, e) in self.coefficients.iter().zip(&self.exponents) {
            if *c == 0.0 {
                continue;
            }
            let mut term = T::cst(*c);
            for i in 0..d {
                term = term * powers[i][e[i] as usize];
            }
            value += term;
            for j in 0..d {
                if e[j] == 0 {
                    continue;
                }
                let mut t = T::cst(*c * e[j] as f64);
                for i in 0..d {
                    let p = if i == j { e[i] - 1 } else { e[i] };
                    t = t * powers[i][p as usize];
                }
                grad[j] += t;
            }
        }
        (value, grad)
    }
}

/// A path's length as a polynomial of `coordinates` (model coordinate indices, in the
/// function's argument order).
#[derive(Clone, Debug, PartialEq)]
pub struct FunctionPath {
    pub coordinates: Vec<usize>,
    pub length: MultivariatePolynomial,
}

impl FunctionPath {
    /// Length and `dL/dq` over all `nq` coordinates.
    pub fn length_and_gradient<T: Real>(&self, q: &[T]) -> (T, Vec<T>) {
        let x: Vec<T> = self.coordinates.iter().map(|&c| q[c]).collect();
        let (l, g) = self.length.eval(&x);
        let mut grad = vec![T::zero(); q.len()];
        for (k, &c) in self.coordinates.iter().enumerate() {
            grad[c] += g[k];
        }
        (l, grad)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coefficients_follow_opensims_order_and_the_gradient_is_exact() {
        // Two variables, order 2: 1, y, y^2, x, x y, x^2.
        let p = MultivariatePolynomial::new(2, 2, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
        let (x, y) = (0.3, -0.7);
        let (v, g) = p.eval(&[x, y]);
        let want = 1.0 + 2.0 * y + 3.0 * y * y + 4.0 * x + 5.0 * x * y + 6.0 * x * x;
        assert!((v - want).abs() < 1e-15);
        assert!((g[0] - (4.0 + 5.0 * y + 12.0 * x)).abs() < 1e-15);
        assert!((g[1] - (2.0 + 6.0 * y + 5.0 * x)).abs() < 1e-15);
        assert!(MultivariatePolynomial::new(3, 5, vec![0.0; 55]).unwrap_err().contains("need 56"));
    }
}
