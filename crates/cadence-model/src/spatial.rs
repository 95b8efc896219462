//! Small 3-D vectors, rotations and rigid transforms, generic over the scalar.

use crate::scalar::Real;
use std::ops::{Add, Mul, Neg, Sub};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vec3<T>(pub [T; 3]);

impl<T: Real> Vec3<T> {
    #[inline]
    pub fn new(x: T, y: T, z: T) -> Self {
        Vec3([x, y, z])
    }
    #[inline]
    pub fn zero() -> Self {
        Vec3([T::zero(); 3])
    }
    #[inline]
    pub fn cst(v: [f64; 3]) -> Self {
        Vec3([T::cst(v[0]), T::cst(v[1]), T::cst(v[2])])
    }
    #[inline]
    pub fn x(&self) -> T {
        self.0[0]
    }
    #[inline]
    pub fn y(&self) -> T {
        self.0[1]
    }
    #[inline]
    pub fn z(&self) -> T {
        self.0[2]
    }
    #[inline]
    pub fn dot(&self, o: &Self) -> T {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }
    #[inline]
    pub fn cross(&self, o: &Self) -> Self {
        let a = &self.0;
        let b = &o.0;
        Vec3([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])
    }
    #[inline]
    pub fn scale(&self, s: T) -> Self {
        Vec3([self.0[0] * s, self.0[1] * s, self.0[2] * s])
    }
    #[inline]
    pub fn norm(&self) -> T {
        self.dot(self).sqrt()
    }
    pub fn values(&self) -> [f64; 3] {
        [self.0[0].re(), self.0[1].re(), self.0[2].re()]
    }
}

impl<T: Real> Add for Vec3<T> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Vec3([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}
impl<T: Real> Sub for Vec3<T> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Vec3([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}
impl<T: Real> Neg for Vec3<T> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Vec3([-self.0[0], -self.0[1], -self.0[2]])
    }
}

/// 3x3 matrix, row-major. Used for rotations (orthonormal) and inertia tensors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mat3<T>(pub [[T; 3]; 3]);

impl<T: Real> Mat3<T> {
    pub fn identity() -> Self {
        let (o, z) = (T::one(), T::zero());
        Mat3([[o, z, z], [z, o, z], [z, z, o]])
    }
    pub fn cst(m: [[f64; 3]; 3]) -> Self {
        let mut r = Self::identity();
        for i in 0..3 {
            for j in 0..3 {
                r.0[i][j] = T::cst(m[i][j]);
            }
        }
        r
    }
    /// Rotation by `angle` about the unit `axis` (Rodrigues).
    pub fn rotation(axis: [f64; 3], angle: T) -> Self {
        let (s, c) = (angle.sin(), angle.cos());
        let t = T::one() - c;
        let [x, y, z] = axis;
        Mat3([
            [c + t * (x * x), t * (x * y) - s * z, t * (x * z) + s * y],
            [t * (x * y) + s * z, c + t * (y * y), t * (y * z) - s * x],
            [t * (x * z) - s * y, t * (y * z) + s * x, c + t * (z * z)],
        ])
    }
    /// Body-fixed X-Y-Z rotation sequence (as in OpenSim's orientation triplets).
    pub fn from_body_xyz(angles: [f64; 3]) -> Self {
        Self::rotation([1.0, 0.0, 0.0], T::cst(angles[0]))
            .mul_mat(&Self::rotation([0.0, 1.0, 0.0], T::cst(angles[1])))
            .mul_mat(&Self::rotation([0.0, 0.0, 1.0], T::cst(angles[2])))
    }
    #[inline]
    pub fn mul_vec(&self, v: &Vec3<T>) -> Vec3<T> {
        let m = &self.0;
        let v = &v.0;
        Vec3([
            m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
        ])
    }
    /// Transpose times vector (inverse rotation).
    #[inline]
    pub fn tmul_vec(&self, v: &Vec3<T>) -> Vec3<T> {
        let m = &self.0;
        let v = &v.0;
        Vec3([
            m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
            m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
            m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
        ])
    }
    pub fn mul_mat(&self, o: &Self) -> Self {
        let mut r = Self::identity();
        for i in 0..3 {
            for j in 0..3 {
                r.0[i][j] = self.0[i][0] * o.0[0][j] + self.0[i][1] * o.0[1][j] + self.0[i][2] * o.0[2][j];
            }
        }
        r
    }
    /// `self * m` for a constant matrix (cheaper than lifting `m`: each product is scalar times f64).
    pub fn mul_const(&self, m: &Mat3<f64>) -> Self {
        let mut r = *self;
        for i in 0..3 {
            for j in 0..3 {
                r.0[i][j] = self.0[i][0] * m.0[0][j] + self.0[i][1] * m.0[1][j] + self.0[i][2] * m.0[2][j];
            }
        }
        r
    }

    /// `self * rotation(axis, angle)`, with the common principal axes done in 12 products.
    pub fn rotate_about(&self, axis: [f64; 3], angle: T) -> Self {
        let (s, c) = (angle.sin(), angle.cos());
        // Columns (a, b) of self mix as a' = c a + s b, b' = -s a + c b for a rotation about the
        // remaining principal axis.
        let pair = match axis {
            [0.0, 0.0, 1.0] => Some((0, 1, 1.0)),
            [0.0, 0.0, -1.0] => Some((0, 1, -1.0)),
            [1.0, 0.0, 0.0] => Some((1, 2, 1.0)),
            [-1.0, 0.0, 0.0] => Some((1, 2, -1.0)),
            [0.0, 1.0, 0.0] => Some((2, 0, 1.0)),
            [0.0, -1.0, 0.0] => Some((2, 0, -1.0)),
            _ => None,
        };
        match pair {
            Some((a, b, sign)) => {
                let s = s * sign;
                let mut r = *self;
                for i in 0..3 {
                    let (x, y) = (self.0[i][a], self.0[i][b]);
                    r.0[i][a] = x * c + y * s;
                    r.0[i][b] = y * c - x * s;
                }
                r
            }
            None => self.mul_mat(&Mat3::rotation(axis, angle)),
        }
    }

    pub fn transpose(&self) -> Self {
        let mut r = *self;
        for i in 0..3 {
            for j in 0..3 {
                r.0[i][j] = self.0[j][i];
            }
        }
        r
    }
}

impl<T: Real> Mul<Vec3<T>> for Mat3<T> {
    type Output = Vec3<T>;
    fn mul(self, v: Vec3<T>) -> Vec3<T> {
        self.mul_vec(&v)
    }
}

/// Rigid transform: a point `p` in the child frame is at `rot * p + pos` in the parent frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform<T> {
    pub rot: Mat3<T>,
    pub pos: Vec3<T>,
}

impl<T: Real> Transform<T> {
    pub fn identity() -> Self {
        Transform { rot: Mat3::identity(), pos: Vec3::zero() }
    }
    pub fn translation(p: Vec3<T>) -> Self {
        Transform { rot: Mat3::identity(), pos: p }
    }
    pub fn rotation(r: Mat3<T>) -> Self {
        Transform { rot: r, pos: Vec3::zero() }
    }
    /// Lift an `f64` transform into any scalar.
    pub fn lift(t: &Transform<f64>) -> Self {
        let mut rot = Mat3::identity();
        for i in 0..3 {
            for j in 0..3 {
                rot.0[i][j] = T::cst(t.rot.0[i][j]);
            }
        }
        Transform { rot, pos: Vec3::cst(t.pos.0) }
    }
    /// `self * o`: first `o`, then `self`.
    pub fn compose(&self, o: &Self) -> Self {
        Transform { rot: self.rot.mul_mat(&o.rot), pos: self.rot.mul_vec(&o.pos) + self.pos }
    }
    /// `self * o` for a constant transform; skips the rotation when `o`'s is the identity.
    pub fn compose_const(&self, o: &Transform<f64>) -> Self {
        let pos = self.rot.mul_vec(&Vec3::cst(o.pos.0)) + self.pos;
        if o.rot == Mat3::<f64>::identity() {
            Transform { rot: self.rot, pos }
        } else {
            Transform { rot: self.rot.mul_const(&o.rot), pos }
        }
    }

    pub fn inverse(&self) -> Self {
        let rt = self.rot.transpose();
        Transform { rot: rt, pos: -rt.mul_vec(&self.pos) }
    }
    #[inline]
    pub fn apply(&self, p: &Vec3<T>) -> Vec3<T> {
        self.rot.mul_vec(p) + self.pos
    }
}

impl Transform<f64> {
    /// From OpenSim-style translation and body-fixed XYZ orientation.
    pub fn from_xyz(translation: [f64; 3], orientation: [f64; 3]) -> Self {
        Transform { rot: Mat3::from_body_xyz(orientation), pos: Vec3(translation) }
    }
}
