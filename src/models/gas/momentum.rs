//! The momentum predictor of the gas (equation (3) of [`super`] with p′ⁿ and Gⁿ): one
//! assembler for both velocity components, each seen in its own [`Frame`] (along and
//! across the component), the explicit fluxes (the deferred high-order convection
//! correction, the transpose and dilatation stress), the implicit rows (BDF mass term,
//! drag K, upwind convection and α μ ∇u diffusion, sources), the BiCGSTAB solve and the
//! explicit evaluation that restores the discrete balance to round-off.

use crate::boundary::{Boundaries, Boundary, Side};
use crate::fields::CellField;
use crate::grid::{Grid, wrap_once};
use crate::operators::Convection;
use crate::solvers::stencil::{BiCgStab, E, N, S, Stencil5, W};
use std::time::Instant;

use super::*;

/// One velocity component seen in its own frame: `a` runs along the component, `b`
/// across it. The x-component uses (a, b) = (i, j), the y-component (a, b) = (j, i);
/// strides map frame indices to the flat layouts of [`crate::grid`].
#[derive(Debug, Clone, Copy)]
pub(super) struct Frame {
    /// The velocity component, 0 (x) or 1 (y).
    pub(super) component: usize,
    /// Cells along a and across (b).
    pub(super) n_along: usize,
    pub(super) n_across: usize,
    /// Cell sizes along a and across, m.
    pub(super) h_along: f64,
    pub(super) h_across: f64,
    pub(super) periodic_along: bool,
    pub(super) periodic_across: bool,
    /// Strides (per a, per b) of the cells, the normal faces (this component's), the
    /// tangential faces (the other component's) and the grid nodes in their flat arrays.
    pub(super) cell: (usize, usize),
    pub(super) normal_stride: (usize, usize),
    pub(super) tangential_stride: (usize, usize),
    pub(super) node_stride: (usize, usize),
    /// The boundaries, and the sides at the ends of a (low, high) and of b.
    pub(super) boundaries: Boundaries,
    pub(super) a_sides: [Side; 2],
    pub(super) b_sides: [Side; 2],
}

impl Frame {
    pub(super) fn x(g: &Grid, bc: &Boundaries) -> Self {
        Frame {
            component: 0,
            n_along: g.nx,
            n_across: g.ny,
            h_along: g.dx,
            h_across: g.dy,
            periodic_along: bc.periodic_x(),
            periodic_across: bc.periodic_y(),
            cell: (1, g.nx),
            normal_stride: (1, g.nx + 1),
            tangential_stride: (1, g.nx),
            node_stride: (1, g.nx + 1),
            boundaries: *bc,
            a_sides: [Side::Left, Side::Right],
            b_sides: [Side::Bottom, Side::Top],
        }
    }

    pub(super) fn y(g: &Grid, bc: &Boundaries) -> Self {
        Frame {
            component: 1,
            n_along: g.ny,
            n_across: g.nx,
            h_along: g.dy,
            h_across: g.dx,
            periodic_along: bc.periodic_y(),
            periodic_across: bc.periodic_x(),
            cell: (g.nx, 1),
            normal_stride: (g.nx, 1),
            tangential_stride: (g.nx + 1, 1),
            node_stride: (g.nx + 1, 1),
            boundaries: *bc,
            a_sides: [Side::Bottom, Side::Top],
            b_sides: [Side::Left, Side::Right],
        }
    }

    /// The condition of the normal face of row b at the low (a = 0) or high (a = na)
    /// end of a, looked up by the face's centre along its side.
    pub(super) fn a_end(&self, high: bool, b: usize) -> Boundary {
        self.boundaries
            .face(self.a_sides[high as usize], b, self.h_across)
    }

    /// The condition at the low or high end of b beside the normal face a (at a·ha
    /// along that side).
    pub(super) fn b_end(&self, high: bool, a: usize) -> Boundary {
        self.boundaries
            .at(self.b_sides[high as usize], a as f64 * self.h_along)
    }

    /// Number of normal-face positions along a that are unknowns of the stencil.
    pub(super) fn nua(&self) -> usize {
        if self.periodic_along {
            self.n_along
        } else {
            self.n_along + 1
        }
    }

    #[inline(always)]
    pub(super) fn c(&self, a: usize, b: usize) -> usize {
        a * self.cell.0 + b * self.cell.1
    }
    #[inline(always)]
    pub(super) fn n(&self, a: usize, b: usize) -> usize {
        a * self.normal_stride.0 + b * self.normal_stride.1
    }
    #[inline(always)]
    pub(super) fn t(&self, a: usize, b: usize) -> usize {
        a * self.tangential_stride.0 + b * self.tangential_stride.1
    }
    #[inline(always)]
    pub(super) fn k(&self, a: usize, b: usize) -> usize {
        a * self.node_stride.0 + b * self.node_stride.1
    }

    /// Normal-face position a + off, wrapped when periodic; None outside 0..=na.
    #[inline(always)]
    pub(super) fn face_a(&self, a: usize, off: isize) -> Option<usize> {
        if self.periodic_along {
            wrap(a, off, self.n_along, true)
        } else {
            let x = a as isize + off;
            if x >= 0 && x <= self.n_along as isize {
                Some(x as usize)
            } else {
                None
            }
        }
    }

    /// Cell position a + off along a, wrapped when periodic; None outside 0..n_along.
    #[inline(always)]
    pub(super) fn cell_a(&self, a: usize, off: isize) -> Option<usize> {
        wrap(a, off, self.n_along, self.periodic_along)
    }

    /// Row (cell or normal-face) position b + off across, wrapped when periodic.
    #[inline(always)]
    pub(super) fn row_b(&self, b: usize, off: isize) -> Option<usize> {
        wrap(b, off, self.n_across, self.periodic_across)
    }
}

#[inline(always)]
pub(super) fn wrap(x: usize, off: isize, n: usize, periodic: bool) -> Option<usize> {
    // Offsets are small (|off| ≤ 2 < n), so one correction replaces a division.
    let y = x as isize + off;
    let n = n as isize;
    if y >= 0 && y < n {
        Some(y as usize)
    } else if periodic {
        Some(if y < 0 { y + n } else { y - n } as usize)
    } else {
        None
    }
}

/// The arrays of one momentum component's equation.
#[derive(Debug, Clone)]
pub(super) struct MomentumWork {
    pub(super) flux_cell: Vec<f64>,
    pub(super) flux_corner: Vec<f64>,
    pub(super) stencil: Stencil5,
    /// Whether the stencil's neighbour indices, which depend on the frame alone, have
    /// been written (by the first assembly; later ones write the coefficients only).
    pub(super) indexed: bool,
    pub(super) sol: Vec<f64>,
    pub(super) resid: Vec<f64>,
    pub(super) bicg: BiCgStab,
}

/// What the two momentum components of one step share.
pub(super) struct MomentumStep<'a> {
    pub(super) settings: &'a GasSettings,
    pub(super) dt: f64,
    /// BDF coefficients (a0, a1, a2).
    pub(super) coefficients: (f64, f64, f64),
    pub(super) g_mean: f64,
}

impl MomentumStep<'_> {
    /// Assembles and solves one component's predictor, then the conservative
    /// evaluation u* = u + r/M and the face coefficient β = α/M of the pressure
    /// equation. Returns the seconds of assembly and of solve, and the iterations.
    pub(super) fn solve(
        &self,
        fr: &Frame,
        inputs: &FrameInputs,
        w: &mut MomentumWork,
        ustar: &mut [f64],
        beta: &mut [f64],
    ) -> Result<[f64; 3], GasError> {
        let t0 = Instant::now();
        let (a0, _, _) = self.coefficients;
        let (dt, rho) = (self.dt, self.settings.density);
        let (al, kk, uext) = (inputs.alpha_faces, inputs.k, inputs.u_ext);
        explicit_fluxes(
            fr,
            inputs,
            self.settings,
            &mut w.flux_cell,
            &mut w.flux_corner,
        );
        let st = &mut w.stencil;
        assemble(
            fr,
            inputs,
            self.settings,
            dt,
            self.coefficients,
            self.g_mean,
            &w.flux_cell,
            &w.flux_corner,
            st,
            !w.indexed,
        );
        w.indexed = true;
        st.find_rows(fr.nua());
        let t1 = Instant::now();
        let nrow = st.n();
        w.sol.resize(nrow, 0.0);
        w.resid.resize(nrow, 0.0);
        for run in fr.runs() {
            for k in 0..run.len {
                w.sol[run.row + run.stride * k] = uext[run.face + k];
            }
        }
        let stats = w.bicg.solve(
            st,
            &mut w.sol,
            self.settings.momentum_tolerance,
            self.settings.max_iterations,
        );
        if !stats.converged {
            return Err(GasError::NotConverged {
                what: if fr.component == 0 {
                    "x-momentum"
                } else {
                    "y-momentum"
                },
                residual: stats.relative_residual,
            });
        }
        // Conservative evaluation: u ← u + r / M, M the mass-and-drag diagonal.
        st.apply(&w.sol, &mut w.resid);
        for run in fr.runs() {
            let Run {
                face,
                row,
                stride,
                len,
                fixed,
            } = run;
            let faces = face..face + len;
            let (al0, kk) = (&al[0][faces.clone()], &kk[faces.clone()]);
            let (ustar, beta) = (&mut ustar[faces.clone()], &mut beta[faces]);
            let (sol, rhs, resid) = (&w.sol[row..], &st.b[row..], &w.resid[row..]);
            if fixed {
                for k in 0..len {
                    ustar[k] = sol[stride * k];
                    beta[k] = 0.0;
                }
                continue;
            }
            for k in 0..len {
                let m = a0 * rho * al0[k] / dt + kk[k];
                let r = stride * k;
                ustar[k] = sol[r] + (rhs[r] - resid[r]) / m;
                beta[k] = al0[k] / m;
            }
        }
        // Periodic copy, outlet faces (zero-gradient predictor, β of the face).
        for b in 0..fr.n_across {
            if fr.periodic_along {
                ustar[fr.n(fr.n_along, b)] = ustar[fr.n(0, b)];
                beta[fr.n(fr.n_along, b)] = beta[fr.n(0, b)];
            }
            for (high, a, inner) in [(false, 0, 1), (true, fr.n_along, fr.n_along - 1)] {
                if matches!(fr.a_end(high, b), Boundary::PressureOutlet { .. }) {
                    let f = fr.n(a, b);
                    ustar[f] = ustar[fr.n(inner, b)];
                    let m = a0 * rho * al[0][f] / dt + kk[f];
                    beta[f] = al[0][f] / m;
                }
            }
        }
        let t2 = Instant::now();
        Ok([
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            stats.iterations as f64,
        ])
    }
}

/// The arrays one momentum component is assembled from, in its frame's layouts.
pub(super) struct FrameInputs<'a> {
    /// Normal velocity at n and n−1, and extrapolated to n+1 (normal faces).
    pub(super) u_now: &'a [f64],
    pub(super) u_prev: &'a [f64],
    pub(super) u_ext: &'a [f64],
    /// Extrapolated tangential velocity (tangential faces).
    pub(super) w_ext: &'a [f64],
    /// α on the normal faces at n+1, n, n−1.
    pub(super) alpha_faces: [&'a [f64]; 3],
    /// Mass fluxes ρ α u (extrapolated) on normal and tangential faces.
    pub(super) flux_normal: &'a [f64],
    pub(super) flux_tangential: &'a [f64],
    pub(super) alpha_cell: &'a [f64],
    pub(super) alpha_node: &'a [f64],
    pub(super) p: &'a [f64],
    pub(super) k: &'a [f64],
    pub(super) us: &'a [f64],
}

/// Explicit fluxes (per unit area, outward in +a / +b) of the deferred convection
/// correction and of the explicit viscous stress, at cell centres and nodes.
///
/// The positions whose neighbours all exist without wrapping go by strips along the
/// frame's contiguous direction ([`strips`]); the others (a row's ends, the seams, the
/// sides) by [`Explicit::cell`] and [`Explicit::node`] with the wrapping index tests.
/// The same expressions either way ([`explicit_fluxes_by_position`] is the reference).
#[inline(never)]
pub(super) fn explicit_fluxes(
    fr: &Frame,
    inp: &FrameInputs,
    set: &GasSettings,
    fc: &mut [f64],
    fk: &mut [f64],
) {
    let ex = Explicit::new(fr, inp, set);
    // Cell centres (a, b), a ∈ 0..n_along: between normal faces a and a+1. Inner: the
    // faces a − 1 and a + 2 of the correction exist and none wraps.
    let inner = 1..fr.n_along.saturating_sub(2);
    if fr.component == 0 {
        for b in 0..fr.n_across {
            for a in (0..fr.n_along).filter(|a| !inner.contains(a)) {
                fc[fr.c(a, b)] = ex.cell_at(a, b);
            }
            if !inner.is_empty() {
                let first = fr.c(inner.start, b);
                strips::cells(&ex, inner.start, b, inner.len(), &mut fc[first..]);
            }
        }
    } else {
        for a in 0..fr.n_along {
            if inner.contains(&a) {
                let first = fr.c(a, 0);
                strips::cells(&ex, a, 0, fr.n_across, &mut fc[first..]);
            } else {
                for b in 0..fr.n_across {
                    fc[fr.c(a, b)] = ex.cell_at(a, b);
                }
            }
        }
    }
    // Nodes (a, b), a ∈ 0..n_along (a = na is the periodic copy or unused), b ∈ 0..=nb.
    if fr.component == 0 {
        for b in 0..=fr.n_across {
            let (bt, across) = fr.node_rows(b);
            fk[fr.k(0, b)] = ex.node_at(0, b);
            match across {
                Some((bw, bm, Some(b2), Some(b1))) if fr.n_along > 1 => {
                    let first = fr.k(1, b);
                    let rows = (bw, bm, b2, b1);
                    strips::nodes(&ex, (1, b), rows, bt, fr.n_along - 1, &mut fk[first..]);
                }
                _ => {
                    for a in 1..fr.n_along {
                        fk[fr.k(a, b)] = ex.node(a, b, bt, (a - 1, a), across);
                    }
                }
            }
        }
    } else {
        // Along b, the nodes 2 ≤ b ≤ nb − 2 have their rows of the correction across
        // (b, b − 1, b − 2, b + 1) without wrapping.
        let inner_b = 2..fr.n_across.saturating_sub(1);
        for a in 0..fr.n_along {
            if a == 0 || inner_b.is_empty() {
                for b in 0..=fr.n_across {
                    fk[fr.k(a, b)] = ex.node_at(a, b);
                }
                continue;
            }
            for b in (0..=fr.n_across).filter(|b| !inner_b.contains(b)) {
                fk[fr.k(a, b)] = ex.node_at(a, b);
            }
            let b = inner_b.start;
            let first = fr.k(a, b);
            let rows = (b, b - 1, b - 2, b + 1);
            strips::nodes(&ex, (a, b), rows, b, inner_b.len(), &mut fk[first..]);
        }
    }
}

/// [`explicit_fluxes`] position by position with [`Explicit::cell_at`] and
/// [`Explicit::node_at`]: the reference the strips are tested against.
#[cfg(test)]
pub(super) fn explicit_fluxes_by_position(
    fr: &Frame,
    inp: &FrameInputs,
    set: &GasSettings,
    fc: &mut [f64],
    fk: &mut [f64],
) {
    let ex = Explicit::new(fr, inp, set);
    for b in 0..fr.n_across {
        for a in 0..fr.n_along {
            fc[fr.c(a, b)] = ex.cell_at(a, b);
        }
    }
    for b in 0..=fr.n_across {
        for a in 0..fr.n_along {
            fk[fr.k(a, b)] = ex.node_at(a, b);
        }
    }
}

impl Frame {
    /// Node row b's stored tangential-face row and its rows of the correction across
    /// (b wrapped, b − 1, b − 2, b + 1; None on a non-periodic side).
    #[inline(always)]
    pub(super) fn node_rows(&self, b: usize) -> (usize, NodeRows) {
        let interior_b = self.periodic_across || (b > 0 && b < self.n_across);
        let across = interior_b.then(|| {
            let bw = wrap_once(b, self.n_across);
            (
                bw,
                self.row_b(bw, -1).unwrap(),
                self.row_b(bw, -2),
                self.row_b(bw, 1),
            )
        });
        let bt = if self.periodic_across {
            wrap_once(b, self.n_across)
        } else {
            b
        };
        (bt, across)
    }
}

/// The rows (b, b − 1, b − 2, b + 1) of a node's correction across.
pub(super) type NodeRows = Option<(usize, usize, Option<usize>, Option<usize>)>;

/// What the explicit fluxes of one component are computed from.
pub(super) struct Explicit<'a> {
    pub(super) fr: &'a Frame,
    pub(super) inp: &'a FrameInputs<'a>,
    pub(super) mu: f64,
    pub(super) conv: Convection,
}

impl<'a> Explicit<'a> {
    pub(super) fn new(fr: &'a Frame, inp: &'a FrameInputs<'a>, set: &GasSettings) -> Self {
        Explicit {
            fr,
            inp,
            mu: set.viscosity,
            conv: set.convection,
        }
    }

    /// The flux at cell centre (a, b), its faces along found with the wrapping tests.
    #[inline(always)]
    pub(super) fn cell_at(&self, a: usize, b: usize) -> f64 {
        let fr = self.fr;
        let along = (fr.face_a(a, 1).unwrap(), fr.face_a(a, -1), fr.face_a(a, 2));
        self.cell(a, b, along)
    }

    /// The flux at node (a, b), a ∈ 0..n_along, its cells and rows found with the wrapping
    /// tests (0 at a = 0 on a non-periodic side).
    #[inline(always)]
    pub(super) fn node_at(&self, a: usize, b: usize) -> f64 {
        let fr = self.fr;
        let (bt, across) = fr.node_rows(b);
        if a > 0 {
            self.node(a, b, bt, (a - 1, a), across)
        } else if fr.periodic_along {
            self.node(0, b, bt, (fr.cell_a(0, -1).unwrap(), 0), across)
        } else {
            0.0
        }
    }

    /// The flux at cell centre (a, b); `(a1, am, a2)` are the normal faces a + 1, a − 1
    /// and a + 2 (None past a non-periodic end).
    #[inline(always)]
    pub(super) fn cell(
        &self,
        a: usize,
        b: usize,
        (a1, am, a2): (usize, Option<usize>, Option<usize>),
    ) -> f64 {
        let Explicit { fr, inp, .. } = *self;
        let u = inp.u_ext;
        let f0 = fr.n(a, b);
        let f1 = fr.n(a1, b);
        let flux = 0.5 * (inp.flux_normal[f0] + inp.flux_normal[f1]);
        let pos = am.map(|am| (u[fr.n(am, b)], u[f0], u[f1]));
        let neg = a2.map(|a2| (u[fr.n(a2, b)], u[f1], u[f0]));
        // Tangential faces b and b+1 of this cell (row nb is stored for walls and, as a
        // copy of row 0, for a periodic seam).
        let w = (inp.w_ext[fr.t(a, b)], inp.w_ext[fr.t(a, b + 1)]);
        self.cell_flux(
            flux,
            pos,
            neg,
            (u[f0], u[f1]),
            w,
            inp.alpha_cell[fr.c(a, b)],
        )
    }

    /// The one definition of a cell centre's explicit flux: the deferred correction of
    /// the mass flux `flux` ([`deferred`]; `pos`, `neg` the (far, upwind, downwind)
    /// velocities of either upwind side, `None` past a non-periodic end) less the
    /// transpose and dilatation stress α μ (∂u/∂n − ⅔ ∇·u), from the normal velocities
    /// `u` of the faces a and a + 1, the tangential ones `w` of the faces b and b + 1 and
    /// the cell's α. The position by position path and the strips both call it.
    #[inline(always)]
    pub(super) fn cell_flux(
        &self,
        flux: f64,
        pos: Option<(f64, f64, f64)>,
        neg: Option<(f64, f64, f64)>,
        u: (f64, f64),
        w: (f64, f64),
        alpha: f64,
    ) -> f64 {
        let corr = deferred(self.conv, flux, pos, neg);
        let dudn = (u.1 - u.0) / self.fr.h_along;
        let dwdt = (w.1 - w.0) / self.fr.h_across;
        let tau = alpha * self.mu * (dudn - 2.0 / 3.0 * (dudn + dwdt));
        corr - tau
    }

    /// The flux at node (a, b), between cells `am` = a − 1 and `ac` = a (wrapped);
    /// `across` the rows (b, b − 1, b − 2, b + 1) of the correction, None on a
    /// non-periodic side; `bt` the stored tangential-face row of the node.
    #[inline(always)]
    pub(super) fn node(
        &self,
        a: usize,
        b: usize,
        bt: usize,
        (am, ac): (usize, usize),
        across: NodeRows,
    ) -> f64 {
        let Explicit { fr, inp, .. } = *self;
        let u = inp.u_ext;
        let w = (inp.w_ext[fr.t(am, bt)], inp.w_ext[fr.t(ac, bt)]);
        let alpha = inp.alpha_node[fr.k(a, b)];
        match across {
            Some((bw, bm, b2, b1)) => {
                let flux =
                    0.5 * (inp.flux_tangential[fr.t(am, bw)] + inp.flux_tangential[fr.t(ac, bw)]);
                let pos = b2.map(|b2| (u[fr.n(a, b2)], u[fr.n(a, bm)], u[fr.n(a, bw)]));
                let neg = b1.map(|b1| (u[fr.n(a, b1)], u[fr.n(a, bw)], u[fr.n(a, bm)]));
                self.node_flux(flux, pos, neg, w, alpha)
            }
            None => self.node_flux(0.0, None, None, w, alpha),
        }
    }

    /// The one definition of a node's explicit flux: the deferred correction across
    /// ([`deferred`], as for a cell) less the transpose stress α μ ∂w/∂n, from the
    /// tangential velocities `w` west and east of the node and the node's α.
    #[inline(always)]
    pub(super) fn node_flux(
        &self,
        flux: f64,
        pos: Option<(f64, f64, f64)>,
        neg: Option<(f64, f64, f64)>,
        w: (f64, f64),
        alpha: f64,
    ) -> f64 {
        let corr = deferred(self.conv, flux, pos, neg);
        let dwdn = (w.1 - w.0) / self.fr.h_along;
        let tau = alpha * self.mu * dwdn;
        corr - tau
    }
}

/// The deferred correction `flux · (φ_f − φ_C)` of a face: (far, upwind, downwind) =
/// `pos` where flux ≥ 0, else `neg`; none for upwind convection or where that side has
/// no far neighbour (`None`).
#[inline(always)]
pub(super) fn deferred(
    conv: Convection,
    flux: f64,
    pos: Option<(f64, f64, f64)>,
    neg: Option<(f64, f64, f64)>,
) -> f64 {
    if conv == Convection::Upwind {
        return 0.0;
    }
    match if flux >= 0.0 { pos } else { neg } {
        Some((far, up, down)) => flux * conv.correction(far, up, down),
        None => 0.0,
    }
}

/// The faces, cells and rows the predictor row of normal face (a, b) reaches besides
/// its own: cell a − 1 (west of the face), normal faces a ± 1, and the rows b ± 1
/// (None past a non-periodic side), all wrapped where periodic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Reach {
    pub(super) cell_w: usize,
    pub(super) face_e: usize,
    pub(super) face_w: usize,
    pub(super) north: Option<usize>,
    pub(super) south: Option<usize>,
}

impl Frame {
    /// The reach of face (a, b), any a of the stencil but a non-periodic end.
    #[inline(always)]
    pub(super) fn reach(&self, a: usize, north: Option<usize>, south: Option<usize>) -> Reach {
        Reach {
            cell_w: self.cell_a(a, -1).unwrap(),
            face_e: self.face_a(a, 1).unwrap(),
            face_w: self.face_a(a, -1).unwrap(),
            north,
            south,
        }
    }

    /// The faces whose reach along a wraps nowhere: 1 ≤ a ≤ na − 2.
    pub(super) fn inner_faces(&self) -> std::ops::Range<usize> {
        1..self.n_along.saturating_sub(1)
    }
}

/// What the rows of one component's predictor are assembled from.
pub(super) struct Assembly<'a> {
    pub(super) fr: &'a Frame,
    pub(super) inp: &'a FrameInputs<'a>,
    /// Explicit fluxes at the cell centres and the nodes.
    pub(super) fc: &'a [f64],
    pub(super) fk: &'a [f64],
    pub(super) rho: f64,
    pub(super) mu: f64,
    pub(super) dt: f64,
    pub(super) bdf: (f64, f64, f64),
    pub(super) gravity: f64,
    pub(super) g_mean: f64,
}

impl<'a> Assembly<'a> {
    pub(super) fn new(
        fr: &'a Frame,
        inp: &'a FrameInputs<'a>,
        set: &GasSettings,
        dt: f64,
        bdf: (f64, f64, f64),
        g_mean: f64,
        (fc, fk): (&'a [f64], &'a [f64]),
    ) -> Self {
        Assembly {
            fr,
            inp,
            fc,
            fk,
            rho: set.density,
            mu: set.viscosity,
            dt,
            bdf,
            gravity: set.gravity[fr.component],
            g_mean,
        }
    }

    /// The row of normal face (a, b), a ∈ 0..nua, its reach found with the wrapping
    /// tests; on a non-periodic a's end, the fixed value of the face.
    #[inline(always)]
    pub(super) fn face_at(&self, st: &mut Stencil5, a: usize, b: usize) {
        let fr = self.fr;
        if !fr.periodic_along && (a == 0 || a == fr.n_along) {
            let row = a + fr.nua() * b;
            for d in 0..4 {
                st.anb[d][row] = 0.0;
                st.nb[d][row] = row as u32;
            }
            st.ap[row] = 1.0;
            st.b[row] = self.inp.u_now[fr.n(a, b)];
            return;
        }
        let (north, south) = (fr.row_b(b, 1), fr.row_b(b, -1));
        self.face(st, a, b, fr.node_row_above(b), fr.reach(a, north, south));
    }

    /// The row of normal face (a, b) whose reach is r; kb1 is node row b + 1 as stored:
    /// its values gathered with the wrapping indices of `r`, its terms
    /// ([`Assembly::row_terms`]), and its neighbours, each inner or, past a
    /// non-periodic b, the side's ghost.
    #[inline(always)]
    pub(super) fn face(&self, st: &mut Stencil5, a: usize, b: usize, kb1: usize, r: Reach) {
        let (fr, inp) = (self.fr, self.inp);
        let nua = fr.nua();
        let comp = fr.component;
        let row = a + nua * b;
        let f = fr.n(a, b);
        let (ca, cw) = (a, r.cell_w);
        let v = RowValues {
            alpha: [
                inp.alpha_faces[0][f],
                inp.alpha_faces[1][f],
                inp.alpha_faces[2][f],
            ],
            u_now: inp.u_now[f],
            u_prev: inp.u_prev[f],
            k: inp.k[f],
            u_solids: inp.us[f],
            p: [inp.p[fr.c(cw, b)], inp.p[fr.c(ca, b)]],
            fc: [self.fc[fr.c(cw, b)], self.fc[fr.c(ca, b)]],
            fk: [self.fk[fr.k(a, b)], self.fk[fr.k(a, kb1)]],
            flux_normal: [
                inp.flux_normal[fr.n(r.face_w, b)],
                inp.flux_normal[f],
                inp.flux_normal[fr.n(r.face_e, b)],
            ],
            flux_south: [
                inp.flux_tangential[fr.t(cw, b)],
                inp.flux_tangential[fr.t(a, b)],
            ],
            flux_north: [
                inp.flux_tangential[fr.t(cw, kb1)],
                inp.flux_tangential[fr.t(a, kb1)],
            ],
            alpha_cell: [inp.alpha_cell[fr.c(cw, b)], inp.alpha_cell[fr.c(ca, b)]],
            alpha_node: [inp.alpha_node[fr.k(a, b)], inp.alpha_node[fr.k(a, b + 1)]],
        };
        let t = self.row_terms(&v);
        let (mut ap, mut rhs) = (t.ap, t.rhs);
        for (dir, nbface) in [(E, r.face_e), (W, r.face_w)] {
            let (to_ap, coefficient) = inner_neighbour(t.outflow[dir], t.diffusion[dir]);
            ap += to_ap;
            st.anb[dir][row] = coefficient;
            st.nb[dir][row] = (nbface + nua * b) as u32;
        }
        for (dir, next, high) in [(N, r.north, true), (S, r.south, false)] {
            let (fout, dcoef) = (t.outflow[dir], t.diffusion[dir]);
            match next {
                Some(bn) => {
                    let (to_ap, coefficient) = inner_neighbour(fout, dcoef);
                    ap += to_ap;
                    st.anb[dir][row] = coefficient;
                    st.nb[dir][row] = (a + nua * bn) as u32;
                }
                None => {
                    st.anb[dir][row] = 0.0;
                    st.nb[dir][row] = row as u32;
                    let side = fr.b_end(high, a);
                    let ghost = side.tangential_ghost(comp);
                    let inflow = match side {
                        Boundary::VelocityInlet { velocity } => velocity[comp],
                        _ => 0.0,
                    };
                    if fout > 0.0 {
                        ap += fout;
                    } else {
                        rhs -= fout * inflow;
                    }
                    ap += dcoef * (1.0 - ghost.s);
                    rhs += dcoef * ghost.t;
                }
            }
        }
        st.ap[row] = ap;
        st.b[row] = rhs;
    }

    /// The one definition of a predictor row's terms (equation (3) of [`super`] on the
    /// normal face): a_P and b of the BDF mass term, the implicit drag, the pressure
    /// gradient of p′ⁿ, gravity, G and the explicit fluxes, and for each neighbour (by
    /// its stencil direction) the mass flux out through the face towards it and its
    /// diffusion coefficient α μ/h². The face by face path and the strips both call it.
    #[inline(always)]
    pub(super) fn row_terms(&self, v: &RowValues) -> RowTerms {
        let (a0, a1, a2) = self.bdf;
        let (rho, mu, dt) = (self.rho, self.mu, self.dt);
        let (ha, hb) = (self.fr.h_along, self.fr.h_across);
        let ap = a0 * rho * v.alpha[0] / dt + v.k;
        let mut rhs = -(a1 * rho * v.alpha[1] * v.u_now + a2 * rho * v.alpha[2] * v.u_prev) / dt
            - v.alpha[0] * (v.p[1] - v.p[0]) / ha
            + v.alpha[0] * rho * self.gravity
            + v.k * v.u_solids;
        if self.fr.component == 1 {
            rhs += v.alpha[0] * self.g_mean;
        }
        rhs -= (v.fc[1] - v.fc[0]) / ha + (v.fk[1] - v.fk[0]) / hb;
        let mut outflow = [0.0; 4];
        let mut diffusion = [0.0; 4];
        // Along: east (cell a, face a + 1), west (cell a − 1, face a − 1), the mass flux
        // through the cell-centre face between two normal faces.
        outflow[E] = 0.5 * (v.flux_normal[1] + v.flux_normal[2]) / ha;
        outflow[W] = -(0.5 * (v.flux_normal[0] + v.flux_normal[1])) / ha;
        diffusion[E] = v.alpha_cell[1] * mu / (ha * ha);
        diffusion[W] = v.alpha_cell[0] * mu / (ha * ha);
        // Across: north (node row b + 1), south (node row b), the mass flux through the
        // node face between cells a − 1 and a.
        outflow[N] = 0.5 * (v.flux_north[0] + v.flux_north[1]) / hb;
        outflow[S] = -(0.5 * (v.flux_south[0] + v.flux_south[1])) / hb;
        diffusion[N] = v.alpha_node[1] * mu / (hb * hb);
        diffusion[S] = v.alpha_node[0] * mu / (hb * hb);
        RowTerms {
            ap,
            rhs,
            outflow,
            diffusion,
        }
    }
}

/// The values a predictor row is made of, gathered at its normal face (a, b); pairs are
/// [west, east] along a (the cells a − 1 and a) and [south, north] across (the node
/// rows b and b + 1).
#[derive(Debug, Clone, Copy)]
pub(super) struct RowValues {
    /// α on the face at n+1, n, n−1.
    pub(super) alpha: [f64; 3],
    pub(super) u_now: f64,
    pub(super) u_prev: f64,
    /// The drag coefficient K and the solids velocity on the face.
    pub(super) k: f64,
    pub(super) u_solids: f64,
    /// p′ⁿ of the cells west and east.
    pub(super) p: [f64; 2],
    /// The explicit fluxes of the cells west and east and of the nodes south and north.
    pub(super) fc: [f64; 2],
    pub(super) fk: [f64; 2],
    /// The normal mass fluxes of the faces a − 1, a and a + 1.
    pub(super) flux_normal: [f64; 3],
    /// The tangential mass fluxes at node rows b and b + 1, west and east halves.
    pub(super) flux_south: [f64; 2],
    pub(super) flux_north: [f64; 2],
    /// α of the cells west and east and of the nodes south and north.
    pub(super) alpha_cell: [f64; 2],
    pub(super) alpha_node: [f64; 2],
}

/// A row's terms before its neighbours are taken ([`Assembly::row_terms`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct RowTerms {
    pub(super) ap: f64,
    pub(super) rhs: f64,
    /// By stencil direction: the mass flux out through the face towards the neighbour
    /// (per unit length across) and the neighbour's diffusion coefficient.
    pub(super) outflow: [f64; 4],
    pub(super) diffusion: [f64; 4],
}

/// An inner neighbour's share of a row: what it adds to a_P and its coefficient, the
/// upwind convection (the outflow to a_P, the inflow to the neighbour) and the
/// diffusion.
#[inline(always)]
pub(super) fn inner_neighbour(outflow: f64, diffusion: f64) -> (f64, f64) {
    (
        outflow.max(0.0) + diffusion,
        (-outflow).max(0.0) + diffusion,
    )
}

/// Assembles the predictor system of one component.
///
/// The inner faces whose rows b ± 1 exist without wrapping go by strips along the
/// frame's contiguous direction ([`strips`]); the others (a row's ends, the seams and,
/// where a is not periodic, the boundary faces with their fixed value) by
/// [`Assembly::face`] with the wrapping index tests. The same expressions either way
/// ([`assemble_by_position`] is the reference). The strips write their rows' neighbour
/// indices only with `indices` (they depend on the frame alone).
#[allow(clippy::too_many_arguments)]
#[inline(never)]
pub(super) fn assemble(
    fr: &Frame,
    inp: &FrameInputs,
    set: &GasSettings,
    dt: f64,
    (a0, a1, a2): (f64, f64, f64),
    g_mean: f64,
    fc: &[f64],
    fk: &[f64],
    st: &mut Stencil5,
    indices: bool,
) {
    let asm = Assembly::new(fr, inp, set, dt, (a0, a1, a2), g_mean, (fc, fk));
    let inner = fr.inner_faces();
    // The y component's face rows whose rows b ± 1 exist without wrapping.
    let inner_b = 1..fr.n_across.saturating_sub(1);
    for b in 0..fr.n_across {
        let by_strip = if fr.component == 0 {
            match (fr.row_b(b, 1), fr.row_b(b, -1)) {
                (Some(north), Some(south)) => Some((north, south)),
                _ => None,
            }
        } else {
            inner_b.contains(&b).then_some((b + 1, b - 1))
        };
        for a in 0..fr.nua() {
            if by_strip.is_none() || !inner.contains(&a) {
                asm.face_at(st, a, b);
            }
        }
        if let (0, Some(rows)) = (fr.component, by_strip) {
            strips::x_row(&asm, st, b, fr.node_row_above(b), rows, indices);
        }
    }
    if fr.component == 1 && !inner_b.is_empty() {
        strips::y_columns(&asm, st, inner, indices);
    }
}

/// [`assemble`] face by face with [`Assembly::face_at`]: the reference the strips are
/// tested against.
#[cfg(test)]
#[allow(clippy::too_many_arguments)]
pub(super) fn assemble_by_position(
    fr: &Frame,
    inp: &FrameInputs,
    set: &GasSettings,
    dt: f64,
    bdf: (f64, f64, f64),
    g_mean: f64,
    fc: &[f64],
    fk: &[f64],
    st: &mut Stencil5,
) {
    let asm = Assembly::new(fr, inp, set, dt, bdf, g_mean, (fc, fk));
    for b in 0..fr.n_across {
        for a in 0..fr.nua() {
            asm.face_at(st, a, b);
        }
    }
}

/// A run of normal faces adjacent in the frame's arrays, from `face` on, and their
/// predictor rows, from `row` on, `stride` apart; `fixed` for faces of a fixed value
/// (a non-periodic a's ends).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Run {
    pub(super) face: usize,
    pub(super) row: usize,
    pub(super) stride: usize,
    pub(super) len: usize,
    pub(super) fixed: bool,
}

impl Frame {
    /// Every normal face of the predictor once, in runs along the direction in which
    /// the frame's arrays are contiguous: rows b of faces along a for the x component
    /// (its ends apart where a is not periodic), columns a along b for the y component.
    pub(super) fn runs(&self) -> impl Iterator<Item = Run> + '_ {
        let nua = self.nua();
        let (x, pa) = (self.component == 0, self.periodic_along);
        let lines = if x { self.n_across } else { nua };
        (0..lines).flat_map(move |line| {
            let mut runs = [None; 3];
            if x {
                let (face, row) = (self.n(0, line), nua * line);
                let run = |a: usize, len: usize, fixed: bool| Run {
                    face: face + a,
                    row: row + a,
                    stride: 1,
                    len,
                    fixed,
                };
                if pa {
                    runs[0] = Some(run(0, nua, false));
                } else {
                    runs[0] = Some(run(0, 1, true));
                    runs[1] = Some(run(1, self.n_along - 1, false));
                    runs[2] = Some(run(self.n_along, 1, true));
                }
            } else {
                runs[0] = Some(Run {
                    face: self.n(line, 0),
                    row: line,
                    stride: nua,
                    len: self.n_across,
                    fixed: !pa && (line == 0 || line == self.n_along),
                });
            }
            runs.into_iter().flatten()
        })
    }

    /// Node row b + 1 as stored (row 0 past the last on a periodic side).
    #[inline(always)]
    pub(super) fn node_row_above(&self, b: usize) -> usize {
        if self.periodic_across {
            wrap_once(b + 1, self.n_across)
        } else {
            b + 1
        }
    }
}

impl GasSolver {
    /// Part 2 of a step: the momentum predictor u* with p′ⁿ and Gⁿ. The x and the y
    /// component are independent equations, assembled and solved side by side (each on
    /// its own arrays, so the result does not depend on which thread takes which); the
    /// wall time of the two is split between assembly and solve as their own times are.
    pub(super) fn momentum_predictor(
        &mut self,
        dt: f64,
        bdf: Bdf,
        alpha_next: &CellField,
        coupling: &Coupling,
        clock: &mut Stopwatch,
        times: &mut StageTimes,
    ) -> Result<[usize; 2], GasError> {
        let g = self.grid.clone();
        let bc = self.boundaries;
        let w = &mut self.work;
        let frames = [Frame::x(&g, &bc), Frame::y(&g, &bc)];
        let [mwx, mwy] = &mut w.momentum;
        let shared = |c: usize| {
            let (un, up, uext, kk, us, al, fn_, ft, wext) = if c == 0 {
                (
                    &self.u.data[..],
                    &self.u_prev.data[..],
                    &w.u_ext.data[..],
                    &coupling.k_x.data[..],
                    &coupling.us_x.data[..],
                    [&w.ax[0].data[..], &w.ax[1].data, &w.ax[2].data],
                    &w.fx.data[..],
                    &w.fy.data[..],
                    &w.v_ext.data[..],
                )
            } else {
                (
                    &self.v.data[..],
                    &self.v_prev.data[..],
                    &w.v_ext.data[..],
                    &coupling.k_y.data[..],
                    &coupling.us_y.data[..],
                    [&w.ay[0].data[..], &w.ay[1].data, &w.ay[2].data],
                    &w.fy.data[..],
                    &w.fx.data[..],
                    &w.u_ext.data[..],
                )
            };
            FrameInputs {
                u_now: un,
                u_prev: up,
                u_ext: uext,
                w_ext: wext,
                alpha_faces: al,
                flux_normal: fn_,
                flux_tangential: ft,
                alpha_cell: &alpha_next.data,
                alpha_node: &w.alpha_node,
                p: &self.p.data,
                k: kk,
                us,
            }
        };
        let (ix, iy) = (shared(0), shared(1));
        let step = MomentumStep {
            settings: &self.settings,
            dt,
            coefficients: bdf.coefficients,
            g_mean: self.g_mean,
        };
        let (rx, ry) = rayon::join(
            || step.solve(&frames[0], &ix, mwx, &mut w.u_star.data, &mut w.beta_x.data),
            || step.solve(&frames[1], &iy, mwy, &mut w.v_star.data, &mut w.beta_y.data),
        );
        let ([ax_s, sx_s, itx], [ay_s, sy_s, ity]) = (rx?, ry?);
        // Wall time of the two side by side, split between assembly and solve as the
        // two components' own times are.
        let wall = clock.take();
        let assembly = ax_s + ay_s;
        let share = if assembly + sx_s + sy_s > 0.0 {
            assembly / (assembly + sx_s + sy_s)
        } else {
            0.5
        };
        times.add(MOMENTUM_ASSEMBLY, wall * share);
        times.add(MOMENTUM_SOLVE, wall * (1.0 - share));
        Ok([itx as usize, ity as usize])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;

    /// The runs of faces take every normal face of the predictor once, with its row
    /// (a + nua b) and whether its value is fixed, on every kind of side.
    #[test]
    fn runs_take_every_face_once() {
        let g = Grid::new(7, 5, 0.1, 0.2);
        let (periodic, wall) = (Boundary::Periodic, Boundary::NoSlipWall);
        for (lr, bt) in [
            (periodic, periodic),
            (wall, periodic),
            (periodic, wall),
            (wall, wall),
        ] {
            let bc = Boundaries {
                left: lr,
                right: lr,
                bottom: bt,
                top: bt,
                ..Boundaries::periodic()
            };
            for fr in [Frame::x(&g, &bc), Frame::y(&g, &bc)] {
                let mut seen = std::collections::BTreeMap::new();
                for run in fr.runs() {
                    for k in 0..run.len {
                        let old = seen.insert(run.face + k, (run.row + run.stride * k, run.fixed));
                        assert!(old.is_none(), "face {} twice", run.face + k);
                    }
                }
                let mut expected = std::collections::BTreeMap::new();
                for b in 0..fr.n_across {
                    for a in 0..fr.nua() {
                        let fixed = !fr.periodic_along && (a == 0 || a == fr.n_along);
                        expected.insert(fr.n(a, b), (a + fr.nua() * b, fixed));
                    }
                }
                assert_eq!(seen, expected, "component {} {bc:?}", fr.component);
            }
        }
    }

    /// The explicit fluxes and the predictor rows by strips are those of every position
    /// by itself (`explicit_fluxes_by_position`, `assemble_by_position`), bit for bit:
    /// both components, every convection scheme, five kinds of sides, grids whose strips
    /// are one entry long or longer than a buffer, and inputs whose fluxes take both
    /// signs and whose velocities repeat (the limiter's zero jump).
    #[test]
    fn strips_are_the_position_by_position_rows() {
        use crate::parcels::random::{Purpose, Stream};
        let periodic = Boundary::Periodic;
        let wall = Boundary::NoSlipWall;
        let inlet = Boundary::VelocityInlet {
            velocity: [0.3, 2.0],
        };
        let outlet = Boundary::PressureOutlet { pressure: 0.0 };
        let sides = [
            (periodic, periodic, periodic, periodic),
            (wall, wall, periodic, periodic),
            (periodic, periodic, wall, Boundary::FreeSlipWall),
            (wall, wall, wall, wall),
            (wall, Boundary::FreeSlipWall, inlet, outlet),
        ];
        let mut rng = Stream::new(11, Purpose::Injection, 0);
        let mut draw = |n: usize, lo: f64, hi: f64| -> Vec<f64> {
            (0..n)
                .map(|k| {
                    // Every seventh value repeated, for jumps of zero.
                    let v = lo + (hi - lo) * rng.uniform();
                    if k % 7 == 3 { 0.25 } else { v }
                })
                .collect()
        };
        for (nx, ny) in [(37, 6), (7, 5), (4, 38), (3, 3)] {
            let g = Grid::new(nx, ny, 0.1, 0.2);
            let (nxf, nyf) = ((nx + 1) * ny, nx * (ny + 1));
            let (ncell, ncorner) = (nx * ny, (nx + 1) * (ny + 1));
            for (left, right, bottom, top) in sides {
                let bc = Boundaries {
                    left,
                    right,
                    bottom,
                    top,
                    ..Boundaries::periodic()
                };
                for (comp, fr) in [Frame::x(&g, &bc), Frame::y(&g, &bc)].iter().enumerate() {
                    let (nn, nt) = if comp == 0 { (nxf, nyf) } else { (nyf, nxf) };
                    // Velocities and fluxes of both signs.
                    let (un, up) = (draw(nn, -1.0, 1.0), draw(nn, -1.0, 1.0));
                    let (uext, wext) = (draw(nn, -1.0, 1.0), draw(nt, -1.0, 1.0));
                    let al: [Vec<f64>; 3] = std::array::from_fn(|_| draw(nn, 0.4, 1.0));
                    let (fn_, ft) = (draw(nn, -1.0, 1.0), draw(nt, -1.0, 1.0));
                    let (a_cell, a_corner) = (draw(ncell, 0.4, 1.0), draw(ncorner, 0.4, 1.0));
                    let p = draw(ncell, -50.0, 50.0);
                    let (k, us) = (draw(nn, 0.0, 300.0), draw(nn, -1.0, 1.0));
                    let inp = FrameInputs {
                        u_now: &un,
                        u_prev: &up,
                        u_ext: &uext,
                        w_ext: &wext,
                        alpha_faces: [&al[0], &al[1], &al[2]],
                        flux_normal: &fn_,
                        flux_tangential: &ft,
                        alpha_cell: &a_cell,
                        alpha_node: &a_corner,
                        p: &p,
                        k: &k,
                        us: &us,
                    };
                    for conv in strips::SCHEMES {
                        let set = GasSettings {
                            convection: conv,
                            viscosity: 0.37,
                            ..GasSettings::default()
                        };
                        let mut fluxes = [(); 2].map(|_| (vec![0.0; ncell], vec![0.0; ncorner]));
                        let [(fc, fk), (fc_ref, fk_ref)] = &mut fluxes;
                        explicit_fluxes(fr, &inp, &set, fc, fk);
                        explicit_fluxes_by_position(fr, &inp, &set, fc_ref, fk_ref);
                        let what = format!("{nx}×{ny} {bc:?} component {comp} {conv:?}");
                        let same = |v: &[f64], r: &[f64], name: &str| {
                            let bad = v
                                .iter()
                                .zip(r)
                                .position(|(v, r)| v.to_bits() != r.to_bits());
                            if let Some(i) = bad {
                                panic!("{name} {i}: {} against {}, {what}", v[i], r[i]);
                            }
                        };
                        same(fc, fc_ref, "cell");
                        same(fk, fk_ref, "node");
                        let mut st = Stencil5::new(fr.nua() * fr.n_across);
                        let mut st_ref = st.clone();
                        // Twice: the second assembly writes no strip's indices and
                        // finds the first's (the coefficients written over a first
                        // set from other inputs).
                        let (dt, bdf, g_mean) = (1e-3, (1.5, -2.0, 0.5), 3.5);
                        let mut fc2 = fc.clone();
                        fc2.reverse();
                        assemble(fr, &inp, &set, dt, bdf, g_mean, &fc2, fk, &mut st, true);
                        assemble(fr, &inp, &set, dt, bdf, g_mean, fc, fk, &mut st, false);
                        assemble_by_position(fr, &inp, &set, dt, bdf, g_mean, fc, fk, &mut st_ref);
                        same(&st.ap, &st_ref.ap, "a_P of row");
                        same(&st.b, &st_ref.b, "b of row");
                        for d in 0..4 {
                            same(&st.anb[d], &st_ref.anb[d], &format!("a_nb {d} of row"));
                            let bad = st.nb[d].iter().zip(&st_ref.nb[d]).position(|(v, r)| v != r);
                            assert!(bad.is_none(), "neighbour {d} of row {bad:?}, {what}");
                        }
                    }
                }
            }
        }
    }
}
