//! SPH smoothing kernels in 2D and 3D.
//!
//! Every kernel is written once as a radial profile `W(r)` with its first and second radial
//! derivatives; the spatial dimension `D` only enters through the normalisation constant, so the
//! same code serves 2D and 3D. The smoothing length `h` is the same for every kernel
//! (`h = h_ratio * dx`, default 1.2 dx); the support radius is `2h` for the compact kernels and
//! `3h` for the truncated Gaussian.
//!
//! | kernel | support | profile | reference |
//! |---|---|---|---|
//! | cubic spline (default) | 2h | M4 B-spline | Monaghan & Lattanzio 1985 |
//! | Wendland C2 | 2h | (1 - q/2)^4 (2q + 1) | Wendland 1995; Dehnen & Aly 2012 |
//! | Poly6 | R = 2h | (R^2 - r^2)^3 | Müller, Charypar & Gross 2003 |
//! | Spiky | R = 2h | (R - r)^3 | Müller, Charypar & Gross 2003 (Desbrun & Gascuel 1996) |
//! | Lucy ("bell") | R = 2h | (1 + 3r/R)(1 - r/R)^3 | Lucy 1977 |
//! | Gaussian | 3h (truncated) | exp(-q^2), renormalised over the truncated support | Gingold & Monaghan 1977 |

use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Which kernel a run uses. Names as written in design and scene files.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum KernelKind {
    /// Monaghan's cubic B-spline, support 2h (default).
    #[default]
    CubicSpline,
    /// Wendland C2, support 2h.
    WendlandC2,
    /// Müller's Poly6, support 2h.
    Poly6,
    /// Müller's Spiky, support 2h (non-zero gradient at r = 0).
    Spiky,
    /// Lucy's quartic "bell", support 2h.
    Lucy,
    /// Gaussian truncated at 3h and renormalised.
    Gaussian,
}

impl KernelKind {
    /// All kernels, for tests and comparisons.
    pub const ALL: [KernelKind; 6] = [
        KernelKind::CubicSpline,
        KernelKind::WendlandC2,
        KernelKind::Poly6,
        KernelKind::Spiky,
        KernelKind::Lucy,
        KernelKind::Gaussian,
    ];

    /// Support radius in units of h.
    pub fn support_factor(self) -> f64 {
        match self {
            KernelKind::Gaussian => 3.0,
            _ => 2.0,
        }
    }

    /// The name used in files (`cubic-spline`, `wendland-c2`, ...).
    pub fn name(self) -> &'static str {
        match self {
            KernelKind::CubicSpline => "cubic-spline",
            KernelKind::WendlandC2 => "wendland-c2",
            KernelKind::Poly6 => "poly6",
            KernelKind::Spiky => "spiky",
            KernelKind::Lucy => "lucy",
            KernelKind::Gaussian => "gaussian",
        }
    }
}

/// erf(3), used to renormalise the 3D Gaussian over its truncated support (Abramowitz & Stegun
/// table 7.1 gives erf(3) = 0.999977909503001).
const ERF_3: f64 = 0.999_977_909_503_001;

/// A kernel of a given kind and smoothing length in `D` dimensions.
#[derive(Clone, Copy, Debug)]
pub struct Kernel<const D: usize> {
    kind: KernelKind,
    h: f64,
    support: f64,
    /// 1 / the length scale of the profile (h for cubic/Wendland/Gaussian, R = support for the
    /// others)
    inv_scale: f64,
    /// sigma times the power of the scale the constants leave out (see [`Kernel::new`])
    amp: f64,
}

impl<const D: usize> Kernel<D> {
    /// A kernel with smoothing length `h` (m).
    pub fn new(kind: KernelKind, h: f64) -> Self {
        assert!(D == 2 || D == 3, "only 2D and 3D kernels exist");
        let support = kind.support_factor() * h;
        let d3 = D == 3;
        let (scale, sigma) = match kind {
            KernelKind::CubicSpline => (
                h,
                if d3 {
                    1.0 / (PI * h.powi(3))
                } else {
                    10.0 / (7.0 * PI * h * h)
                },
            ),
            KernelKind::WendlandC2 => (
                h,
                if d3 {
                    21.0 / (16.0 * PI * h.powi(3))
                } else {
                    7.0 / (4.0 * PI * h * h)
                },
            ),
            KernelKind::Poly6 => {
                let r = support;
                (
                    r,
                    if d3 {
                        315.0 / (64.0 * PI * r.powi(9))
                    } else {
                        4.0 / (PI * r.powi(8))
                    },
                )
            }
            KernelKind::Spiky => {
                let r = support;
                (
                    r,
                    if d3 {
                        15.0 / (PI * r.powi(6))
                    } else {
                        10.0 / (PI * r.powi(5))
                    },
                )
            }
            KernelKind::Lucy => {
                let r = support;
                (
                    r,
                    if d3 {
                        105.0 / (16.0 * PI * r.powi(3))
                    } else {
                        5.0 / (PI * r * r)
                    },
                )
            }
            KernelKind::Gaussian => {
                let e9 = (-9.0f64).exp();
                // integral of exp(-q^2) over the truncated ball, divided by pi^(D/2)
                let truncated = if d3 {
                    ERF_3 - 6.0 / PI.sqrt() * e9
                } else {
                    1.0 - e9
                };
                let base = if d3 {
                    1.0 / (PI.powf(1.5) * h.powi(3))
                } else {
                    1.0 / (PI * h * h)
                };
                (h, base / truncated)
            }
        };
        // Poly6 and Spiky constants above are the usual ones written for support R; Poly6's
        // polynomial is in r^2 - so its constant carries R^9 (3D) / R^8 (2D).
        // Amplitude that turns the dimensionless profile into W: sigma times the power of the
        // scale the constants above leave out (Poly6 and Spiky constants are quoted for
        // dimensional polynomials (R^2 - r^2)^3 and (R - r)^3).
        let amp = match kind {
            KernelKind::Poly6 => sigma * scale.powi(6),
            KernelKind::Spiky => sigma * scale.powi(3),
            _ => sigma,
        };
        Kernel {
            kind,
            h,
            support,
            inv_scale: 1.0 / scale,
            amp,
        }
    }

    /// The kernel kind.
    pub fn kind(&self) -> KernelKind {
        self.kind
    }
    /// Smoothing length h (m).
    pub fn h(&self) -> f64 {
        self.h
    }
    /// Support radius (m): the kernel and its derivatives vanish for r >= support.
    pub fn support(&self) -> f64 {
        self.support
    }

    /// The amplitude that turns the dimensionless profile into W (1/m^D), and 1/scale (1/m):
    /// (1/r) dW/dr = amp f'(r/scale) / scale / r (for the pair kernel in either precision).
    pub(crate) fn profile_constants(&self) -> (f64, f64) {
        (self.amp, self.inv_scale)
    }

    /// The amplitude that turns the dimensionless profile into W (1/m^D).
    #[inline(always)]
    fn amplitude(&self) -> f64 {
        self.amp
    }

    /// Profile f(s), f'(s), f''(s) with s = r / scale, for s inside the support.
    #[inline(always)]
    fn profile(&self, s: f64) -> (f64, f64, f64) {
        profile(self.kind, s)
    }

    /// (1/r) dW/dr (1/m^(D+2)) for 0 < r < support, with the kernel kind fixed at compile time
    /// by `S` (the force loop is compiled once per kernel so the profile is inlined without a
    /// branch on the kind). grad_i W = r_ij * dw_dr_over_r_as(r, 1/r). `S::KIND` must be this
    /// kernel's kind: the caller dispatches on [`Kernel::kind`].
    #[inline(always)]
    pub fn dw_dr_over_r_as<S: Shape>(&self, r: f64, inv_r: f64) -> f64 {
        self.amp * profile(S::KIND, r * self.inv_scale).1 * self.inv_scale * inv_r
    }

    /// W(r) (1/m^D).
    #[inline(always)]
    pub fn w(&self, r: f64) -> f64 {
        if r >= self.support {
            return 0.0;
        }
        self.amplitude() * self.profile(r * self.inv_scale).0
    }

    /// dW/dr (1/m^(D+1)).
    #[inline(always)]
    pub fn dw_dr(&self, r: f64) -> f64 {
        if r >= self.support {
            return 0.0;
        }
        self.amplitude() * self.profile(r * self.inv_scale).1 * self.inv_scale
    }

    /// W(r) and dW/dr together (one profile evaluation).
    #[inline(always)]
    pub fn w_and_dw_dr(&self, r: f64) -> (f64, f64) {
        if r >= self.support {
            return (0.0, 0.0);
        }
        let (f, df, _) = self.profile(r * self.inv_scale);
        (self.amp * f, self.amp * df * self.inv_scale)
    }

    /// W(r) and dW/dr for r < support with the kernel kind fixed at compile time by `S` (see
    /// [`Kernel::dw_dr_over_r_as`]); the same values as [`Kernel::w_and_dw_dr`].
    #[inline(always)]
    pub fn w_and_dw_dr_as<S: Shape>(&self, r: f64) -> (f64, f64) {
        let (f, df, _) = profile(S::KIND, r * self.inv_scale);
        (self.amp * f, self.amp * df * self.inv_scale)
    }

    /// d^2W/dr^2 (1/m^(D+2)).
    #[inline(always)]
    pub fn d2w_dr2(&self, r: f64) -> f64 {
        if r >= self.support {
            return 0.0;
        }
        self.amplitude() * self.profile(r * self.inv_scale).2 * self.inv_scale * self.inv_scale
    }

    /// Gradient of W with respect to x_i for r_ij = x_i - x_j: dW/dr * r_ij / r.
    /// Zero at r = 0, where the direction is undefined.
    #[inline(always)]
    pub fn grad(&self, rij: &SVector<f64, D>, r: f64) -> SVector<f64, D> {
        if r <= 1e-12 * self.h || r >= self.support {
            return SVector::zeros();
        }
        rij * (self.dw_dr(r) / r)
    }

    /// Laplacian of W: W'' + (D - 1) W'/r (for r > 0).
    #[inline]
    pub fn laplacian(&self, r: f64) -> f64 {
        if r >= self.support {
            return 0.0;
        }
        let rr = r.max(1e-9 * self.h);
        self.d2w_dr2(rr) + (D as f64 - 1.0) * self.dw_dr(rr) / rr
    }
}

/// Profile f(s), f'(s), f''(s) of a kernel kind, s = r / scale (dimensionless), for s inside the
/// support, in the float type `T` (f64 everywhere but the mixed-precision force loop, which
/// takes f'(s) in f32). With a constant `kind` the match folds away; the constants are exact in
/// both types, so the f64 profile is the same whatever `T` code computes it.
#[inline(always)]
pub(crate) fn profile<T: Real>(kind: KernelKind, s: T) -> (T, T, T) {
    let c = T::of;
    match kind {
        KernelKind::CubicSpline => {
            // M4 = ((2 - s)^3 - 4 (1 - s)^3_+) / 4: both pieces from one expression, without a
            // branch that neighbours on either side of s = 1 would mispredict
            let t = c(2.0) - s;
            let u = (c(1.0) - s).max(c(0.0));
            (
                c(0.25) * t * t * t - u * u * u,
                c(-0.75) * t * t + c(3.0) * u * u,
                c(1.5) * t - c(6.0) * u,
            )
        }
        KernelKind::WendlandC2 => {
            let t = c(1.0) - c(0.5) * s;
            let t2 = t * t;
            (
                t2 * t2 * (c(2.0) * s + c(1.0)),
                c(-5.0) * s * t2 * t,
                t2 * (c(10.0) * s - c(5.0)),
            )
        }
        KernelKind::Poly6 => {
            // in units of R: (1 - s^2)^3; sigma carries R^6 / R^9 etc.
            let t = c(1.0) - s * s;
            (
                t * t * t,
                c(-6.0) * s * t * t,
                t * (c(30.0) * s * s - c(6.0)),
            )
        }
        KernelKind::Spiky => {
            let t = c(1.0) - s;
            (t * t * t, c(-3.0) * t * t, c(6.0) * t)
        }
        KernelKind::Lucy => {
            let t = c(1.0) - s;
            (
                (c(1.0) + c(3.0) * s) * t * t * t,
                c(-12.0) * s * t * t,
                t * (c(36.0) * s - c(12.0)),
            )
        }
        KernelKind::Gaussian => {
            let e = (-s * s).exp();
            (e, c(-2.0) * s * e, (c(4.0) * s * s - c(2.0)) * e)
        }
    }
}

/// The number types the pair equations are written for: `f64` (one pair at a time), and
/// `wide::f32x8`, eight f32 pairs at once in SIMD lanes (the mixed-precision force loop,
/// `[solver] precision = "mixed"`). Comparisons give a `Mask` and `select` picks by it, so
/// the equations are written without branches on values.
pub trait Real:
    Copy
    + Send
    + Sync
    + 'static
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::Neg<Output = Self>
{
    /// a lane-wise truth value
    type Mask: Copy + std::ops::BitAnd<Output = Self::Mask>;
    /// x rounded to this type, in every lane
    fn of(x: f64) -> Self;
    /// 0
    #[inline(always)]
    fn zero() -> Self {
        Self::of(0.0)
    }
    /// 1
    #[inline(always)]
    fn one() -> Self {
        Self::of(1.0)
    }
    /// the square root
    fn sqrt(self) -> Self;
    /// the larger of the two
    fn max(self, o: Self) -> Self;
    /// the smaller of the two
    fn min(self, o: Self) -> Self;
    /// e^self
    fn exp(self) -> Self;
    /// self < o
    fn lt(self, o: Self) -> Self::Mask;
    /// self > o
    fn gt(self, o: Self) -> Self::Mask;
    /// `t` where `m` holds, else `f`
    fn select(m: Self::Mask, t: Self, f: Self) -> Self;
}

impl Real for f64 {
    type Mask = bool;
    #[inline(always)]
    fn of(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        f64::max(self, o)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        f64::min(self, o)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        f64::exp(self)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn select(m: bool, t: Self, f: Self) -> Self {
        if m {
            t
        } else {
            f
        }
    }
}

/// `Real` for the SIMD vectors of f32 lanes.
macro_rules! real_for_lanes {
    ($($t:ty),*) => {$(
impl Real for $t {
    type Mask = $t;
    #[inline(always)]
    fn of(x: f64) -> Self {
        <$t>::splat(x as f32)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        <$t>::sqrt(self)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        <$t>::max(self, o)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        <$t>::min(self, o)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        <$t>::exp(self)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self {
        self.simd_lt(o)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Self {
        self.simd_gt(o)
    }
    #[inline(always)]
    fn select(m: Self, t: Self, f: Self) -> Self {
        m.select(t, f)
    }
}
    )*};
}
real_for_lanes!(wide::f32x8);

/// A kernel kind known at compile time (the zero-sized types in [`shape`]), so that the force
/// loop is monomorphised per kernel.
pub trait Shape: Copy + Send + Sync {
    /// the kind
    const KIND: KernelKind;
}

/// Zero-sized compile-time kernel kinds.
pub mod shape {
    use super::{KernelKind, Shape};
    macro_rules! shapes {
        ($($name:ident => $kind:ident),*) => {$(
            #[doc = concat!("The ", stringify!($kind), " kernel at compile time.")]
            #[derive(Clone, Copy, Debug)]
            pub struct $name;
            impl Shape for $name {
                const KIND: KernelKind = KernelKind::$kind;
            }
        )*};
    }
    shapes!(Cubic => CubicSpline, Wendland => WendlandC2, Poly6 => Poly6, Spiky => Spiky,
        Lucy => Lucy, Gaussian => Gaussian);
}

/// `$recv.$method::<S>(args)` with `S` the [`shape`] of the kernel kind `$kind`: one compiled
/// copy of the method per kernel, so the profile inlines without a branch on the kind (the
/// force loop, the boundary forces, the mDBC ghost pass).
macro_rules! by_shape {
    ($kind:expr, $recv:ident . $method:ident ( $($arg:expr),* $(,)? )) => {{
        use $crate::sph::kernel::{shape, KernelKind};
        match $kind {
            KernelKind::CubicSpline => $recv.$method::<shape::Cubic>($($arg),*),
            KernelKind::WendlandC2 => $recv.$method::<shape::Wendland>($($arg),*),
            KernelKind::Poly6 => $recv.$method::<shape::Poly6>($($arg),*),
            KernelKind::Spiky => $recv.$method::<shape::Spiky>($($arg),*),
            KernelKind::Lucy => $recv.$method::<shape::Lucy>($($arg),*),
            KernelKind::Gaussian => $recv.$method::<shape::Gaussian>($($arg),*),
        }
    }};
}
pub(crate) use by_shape;

#[cfg(test)]
mod tests {
    use super::*;

    /// Integrate g(r) over the D-ball of radius `support` with a midpoint rule on a Cartesian
    /// lattice of `n` cells per support radius (a "fine quadrature").
    fn lattice_integral<const D: usize>(
        support: f64,
        n: usize,
        g: impl Fn(&SVector<f64, D>) -> SVector<f64, 4>,
    ) -> SVector<f64, 4> {
        let d = support / n as f64;
        let m = n as i64;
        let mut sum = SVector::<f64, 4>::zeros();
        let vol = d.powi(D as i32);
        let mut idx = [-m; 3];
        loop {
            let mut x = SVector::<f64, D>::zeros();
            for k in 0..D {
                x[k] = (idx[k] as f64 + 0.5) * d;
            }
            sum += g(&x) * vol;
            // advance the D-digit counter
            let mut k = 0;
            loop {
                idx[k] += 1;
                if idx[k] < m {
                    break;
                }
                idx[k] = -m;
                k += 1;
                if k == D {
                    return sum;
                }
            }
        }
    }

    fn check_kernel<const D: usize>(kind: KernelKind, n: usize) {
        let h = 0.01;
        let k = Kernel::<D>::new(kind, h);
        let s = k.support();
        let res = lattice_integral::<D>(s, n, |x| {
            let r = x.norm();
            let g = k.grad(x, r);
            let mut out = SVector::<f64, 4>::zeros();
            out[0] = k.w(r);
            // first moments of the gradient: int x_a dW/dx_b dV = -delta_ab (integration by
            // parts with W = 0 on the support sphere); the diagonal terms are even functions,
            // so they test the gradient's scale and sign, not a symmetric cancellation
            out[1] = x[0] * g[0];
            out[2] = x[D - 1] * g[D - 1];
            out[3] = k.laplacian(r);
            out
        });
        assert!(
            (res[0] - 1.0).abs() < 1e-3,
            "{kind:?} {D}D integrates to {} (error {:e})",
            res[0],
            res[0] - 1.0
        );
        // with W(support) != 0 (the truncated Gaussian) the surface term W(R) |B_R| remains:
        // int x dW/dx = W(R) |B_R| - 1
        let ball = if D == 3 {
            4.0 / 3.0 * PI * s.powi(3)
        } else {
            PI * s * s
        };
        let moment = k.amplitude() * k.profile(s * k.inv_scale).0 * ball - 1.0;
        assert!(
            (res[1] - moment).abs() < 2e-3 && (res[2] - moment).abs() < 2e-3,
            "{kind:?} {D}D: int x dW/dx = {}, int z dW/dz = {} (both must be {moment})",
            res[1],
            res[2]
        );
        // the Laplacian integrates to the flux of grad W through the support sphere: zero where
        // W'(support) = 0 (all compact kernels); for the truncated Gaussian it is the tiny flux
        // -|S| W'(3h), so compare with that.
        let area = if D == 3 {
            4.0 * PI * s * s
        } else {
            2.0 * PI * s
        };
        let flux = area * k.amplitude() * k.profile(s * k.inv_scale).1 * k.inv_scale;
        assert!(
            (res[3] - flux).abs() * h * h < 2e-2,
            "{kind:?} {D}D Laplacian integrates to {} (expected flux {})",
            res[3],
            flux
        );
    }

    #[test]
    fn kernels_integrate_to_one_2d() {
        for kind in KernelKind::ALL {
            check_kernel::<2>(kind, 400);
        }
    }

    #[test]
    fn kernels_integrate_to_one_3d() {
        for kind in KernelKind::ALL {
            check_kernel::<3>(kind, 90);
        }
    }

    fn check_derivatives<const D: usize>(kind: KernelKind) {
        let h = 0.02;
        let k = Kernel::<D>::new(kind, h);
        let eps = 1e-7 * h;
        let mut rr = 0.05 * h;
        while rr < k.support() - 2.0 * eps {
            let fd1 = (k.w(rr + eps) - k.w(rr - eps)) / (2.0 * eps);
            let scale1 = k.dw_dr(0.5 * h).abs().max(k.dw_dr(0.05 * h).abs()).max(1.0);
            assert!(
                (fd1 - k.dw_dr(rr)).abs() < 1e-5 * scale1,
                "{kind:?} {D}D dW/dr at r={rr}: analytic {} vs finite difference {}",
                k.dw_dr(rr),
                fd1
            );
            let fd2 = (k.dw_dr(rr + eps) - k.dw_dr(rr - eps)) / (2.0 * eps);
            let scale2 = k
                .d2w_dr2(0.05 * h)
                .abs()
                .max(k.d2w_dr2(1.5 * h).abs())
                .max(1.0);
            // the cubic spline's second derivative jumps at q = 1; skip the kink
            if (rr - h).abs() > 2.0 * eps {
                assert!(
                    (fd2 - k.d2w_dr2(rr)).abs() < 1e-4 * scale2,
                    "{kind:?} {D}D d2W/dr2 at r={rr}: analytic {} vs finite difference {}",
                    k.d2w_dr2(rr),
                    fd2
                );
            }
            // gradient vector = finite difference of W along each axis at an off-axis point
            let mut x = SVector::<f64, D>::zeros();
            x[0] = 0.6 * rr;
            x[D - 1] = 0.8 * rr;
            let g = k.grad(&x, x.norm());
            for a in 0..D {
                let mut xp = x;
                xp[a] += eps;
                let mut xm = x;
                xm[a] -= eps;
                let fd = (k.w(xp.norm()) - k.w(xm.norm())) / (2.0 * eps);
                assert!(
                    (fd - g[a]).abs() < 1e-5 * scale1,
                    "{kind:?} {D}D grad[{a}] at r={rr}: {} vs {}",
                    g[a],
                    fd
                );
            }
            rr += 0.037 * h;
        }
        assert_eq!(k.w(k.support()), 0.0);
        assert_eq!(k.w(k.support() * 1.001), 0.0);
    }

    #[test]
    fn kernel_derivatives_match_finite_differences() {
        for kind in KernelKind::ALL {
            check_derivatives::<2>(kind);
            check_derivatives::<3>(kind);
        }
    }

    /// W and dW/dr written out from the papers, in r and h, independently of `profile()`.
    fn textbook(kind: KernelKind, d3: bool, h: f64, r: f64) -> (f64, f64) {
        let q = r / h;
        let big_r = 2.0 * h; // support of the compact kernels
        let s = r / big_r;
        match kind {
            // Monaghan & Lattanzio 1985, sigma = 10/(7 pi h^2), 1/(pi h^3)
            KernelKind::CubicSpline => {
                let sig = if d3 {
                    1.0 / (PI * h.powi(3))
                } else {
                    10.0 / (7.0 * PI * h * h)
                };
                if q < 1.0 {
                    (
                        sig * (1.0 - 1.5 * q * q + 0.75 * q.powi(3)),
                        sig / h * (-3.0 * q + 2.25 * q * q),
                    )
                } else {
                    (
                        sig * 0.25 * (2.0 - q).powi(3),
                        -sig / h * 0.75 * (2.0 - q).powi(2),
                    )
                }
            }
            // Wendland C2 (Dehnen & Aly 2012 with support 2h): sigma (1 - q/2)^4 (2q + 1)
            KernelKind::WendlandC2 => {
                let sig = if d3 {
                    21.0 / (16.0 * PI * h.powi(3))
                } else {
                    7.0 / (4.0 * PI * h * h)
                };
                let a = 1.0 - 0.5 * q;
                (
                    sig * a.powi(4) * (2.0 * q + 1.0),
                    sig / h * (-5.0 * q * a.powi(3)),
                )
            }
            // Mueller, Charypar & Gross 2003: 315/(64 pi R^9) (R^2 - r^2)^3; 2D 4/(pi R^8)
            KernelKind::Poly6 => {
                let sig = if d3 {
                    315.0 / (64.0 * PI * big_r.powi(9))
                } else {
                    4.0 / (PI * big_r.powi(8))
                };
                let u = big_r * big_r - r * r;
                (sig * u.powi(3), -6.0 * r * sig * u * u)
            }
            // Mueller et al. 2003: 15/(pi R^6) (R - r)^3; 2D 10/(pi R^5)
            KernelKind::Spiky => {
                let sig = if d3 {
                    15.0 / (PI * big_r.powi(6))
                } else {
                    10.0 / (PI * big_r.powi(5))
                };
                (sig * (big_r - r).powi(3), -3.0 * sig * (big_r - r).powi(2))
            }
            // Lucy 1977: 105/(16 pi R^3) (1 + 3 r/R)(1 - r/R)^3; 2D 5/(pi R^2)
            KernelKind::Lucy => {
                let sig = if d3 {
                    105.0 / (16.0 * PI * big_r.powi(3))
                } else {
                    5.0 / (PI * big_r * big_r)
                };
                (
                    sig * (1.0 + 3.0 * s) * (1.0 - s).powi(3),
                    sig / big_r * (-12.0 * s * (1.0 - s).powi(2)),
                )
            }
            // exp(-q^2)/(pi^(D/2) h^D), renormalised over the ball of radius 3h
            KernelKind::Gaussian => {
                let e9 = (-9.0f64).exp();
                let sig = if d3 {
                    1.0 / (PI.powf(1.5) * h.powi(3)) / (ERF_3 - 6.0 / PI.sqrt() * e9)
                } else {
                    1.0 / (PI * h * h) / (1.0 - e9)
                };
                let w = sig * (-q * q).exp();
                (w, -2.0 * q / h * w)
            }
        }
    }

    fn check_textbook<S: Shape, const D: usize>() {
        let h = 0.013;
        let k = Kernel::<D>::new(S::KIND, h);
        for i in 1..200 {
            let r = k.support() * i as f64 / 200.0;
            let (w, dw) = textbook(S::KIND, D == 3, h, r);
            let scale = k.w(0.0);
            assert!(
                (k.w(r) - w).abs() <= 1e-12 * scale,
                "{:?} D={D} r={r}: W {} vs textbook {w}",
                S::KIND,
                k.w(r)
            );
            let dscale = scale / h;
            assert!(
                (k.dw_dr(r) - dw).abs() <= 1e-11 * dscale,
                "{:?} D={D} r={r}: dW/dr {} vs textbook {dw}",
                S::KIND,
                k.dw_dr(r)
            );
            // the force loop's compiled form (grad W = r_ij F, F = (1/r) dW/dr)
            let f = k.dw_dr_over_r_as::<S>(r, 1.0 / r);
            assert!(
                (f - dw / r).abs() <= 1e-11 * dscale / r,
                "{:?} D={D} r={r}: (1/r) dW/dr {f} vs textbook {}",
                S::KIND,
                dw / r
            );
        }
    }

    /// Every kernel, its derivative and the force loop's compiled form against the formulas of
    /// the papers, evaluated independently of the kernel module's profiles.
    #[test]
    fn kernels_match_the_textbook_formulas() {
        fn both<S: Shape>() {
            check_textbook::<S, 2>();
            check_textbook::<S, 3>();
        }
        both::<shape::Cubic>();
        both::<shape::Wendland>();
        both::<shape::Poly6>();
        both::<shape::Spiky>();
        both::<shape::Lucy>();
        both::<shape::Gaussian>();
    }
}
