//! The momentum predictor's explicit fluxes and rows on strips: runs of positions along
//! the direction in which every array of a component's frame is contiguous (a for the
//! x component, whose a runs along x; b for the y component, whose b runs along x). On
//! such a run each value a position reads sits one entry after the previous position's,
//! so the run's inputs are slices of one length and the loops have no branch: the
//! compiler checks their bounds once and runs them vector-wide.
//!
//! A strip of rows gathers each row's values from its slices and takes its terms from
//! the one definition of a row, [`Assembly::row_terms`], as [`Assembly::face`] does for
//! the positions the strips leave; each loop body of the explicit fluxes is the
//! expression of [`Explicit::cell`] or [`Explicit::node`] for a position whose
//! neighbours all exist without wrapping, with its operations in the same order (the
//! upwind choice and the limiter's zero jump taken by selects), so it gives the same
//! bits. The positions at a side, at a seam or
//! past a non-periodic end go by those functions (`explicit_fluxes`, `assemble`).

use super::momentum::{Assembly, Explicit, RowValues, inner_neighbour};
use crate::fields::span;
use crate::operators::Convection;
use crate::solvers::stencil::{E, N, S, Stencil5, W};

/// The most positions a strip of rows takes at once: the y component's rows are
/// strided in the stencil, so they are computed into buffers of this length first.
const STRIP: usize = 32;

// The strips index a stencil's neighbour arrays in this order.
const _: () = assert!(W == 0 && E == 1 && S == 2 && N == 3);

/// The convection schemes by a number, for the strip loops' constant parameter (a
/// scheme known at compile time, so that the limiter's `match` folds away).
pub(super) const SCHEMES: [Convection; 8] = [
    Convection::Upwind,
    Convection::Central,
    Convection::Quick,
    Convection::BoundedQuick,
    Convection::VanLeer,
    Convection::Minmod,
    Convection::Koren,
    Convection::Superbee,
];

/// `$f::<C>($args)` with C the number of `$conv` in [`SCHEMES`]. The match names every
/// scheme, so that a new one does not compile until it has its number here (the test
/// of the strips runs every entry of [`SCHEMES`] against the plain functions).
macro_rules! by_scheme {
    ($conv:expr, $f:ident($($arg:expr),* $(,)?)) => {
        match $conv {
            Convection::Upwind => $f::<0>($($arg),*),
            Convection::Central => $f::<1>($($arg),*),
            Convection::Quick => $f::<2>($($arg),*),
            Convection::BoundedQuick => $f::<3>($($arg),*),
            Convection::VanLeer => $f::<4>($($arg),*),
            Convection::Minmod => $f::<5>($($arg),*),
            Convection::Koren => $f::<6>($($arg),*),
            Convection::Superbee => $f::<7>($($arg),*),
        }
    };
}

/// The explicit fluxes of the `len` cells from (a, b) on along the frame's contiguous
/// direction, into `out` (which starts at the first): cells whose faces a − 1 and a + 2
/// exist without wrapping.
pub(super) fn cells(ex: &Explicit, a: usize, b: usize, len: usize, out: &mut [f64]) {
    by_buffers(len, out, |k0, m, buf| {
        let (a, b) = if ex.fr.component == 0 {
            (a + k0, b)
        } else {
            (a, b + k0)
        };
        by_scheme!(ex.conv, cells_with(ex, a, b, m, buf));
    });
}

/// `out[..len]` from buffers of at most [`STRIP`] entries: `fill(k0, m, buf)` writes
/// entries k0..k0 + m into `buf[..m]`.
#[inline(always)]
fn by_buffers(len: usize, out: &mut [f64], mut fill: impl FnMut(usize, usize, &mut [f64; STRIP])) {
    let mut k0 = 0;
    while k0 < len {
        let m = (len - k0).min(STRIP);
        let mut buf = [0.0; STRIP];
        fill(k0, m, &mut buf);
        out[k0..k0 + m].copy_from_slice(&buf[..m]);
        k0 += m;
    }
}

/// [`cells`] for the scheme `SCHEMES[C]`, `len` ≤ [`STRIP`] cells into a buffer.
#[inline(never)]
fn cells_with<const C: usize>(
    ex: &Explicit,
    a: usize,
    b: usize,
    len: usize,
    out: &mut [f64; STRIP],
) {
    let conv = SCHEMES[C];
    let Explicit { fr, inp, .. } = *ex;
    let u = inp.u_ext;
    let sl = |f, i| span(f, i, len);
    let (fn0, fn1) = (
        sl(inp.flux_normal, fr.n(a, b)),
        sl(inp.flux_normal, fr.n(a + 1, b)),
    );
    let (um, u0) = (sl(u, fr.n(a - 1, b)), sl(u, fr.n(a, b)));
    let (u1, u2) = (sl(u, fr.n(a + 1, b)), sl(u, fr.n(a + 2, b)));
    let (w0, w1) = (sl(inp.w_ext, fr.t(a, b)), sl(inp.w_ext, fr.t(a, b + 1)));
    let ac = sl(inp.alpha_cell, fr.c(a, b));
    let ex = Explicit { conv, ..*ex };
    for (k, out) in out[..len].iter_mut().enumerate() {
        let flux = 0.5 * (fn0[k] + fn1[k]);
        let (pos, neg) = ((um[k], u0[k], u1[k]), (u2[k], u1[k], u0[k]));
        *out = ex.cell_flux(
            flux,
            Some(pos),
            Some(neg),
            (u0[k], u1[k]),
            (w0[k], w1[k]),
            ac[k],
        );
    }
}

/// The explicit fluxes of the `len` nodes from (a, b) on, a ≥ 1 (between cells a − 1
/// and a), into `out`; `(bw, bm, b2, b1)` the rows b, b − 1, b − 2 and b + 1 of the
/// correction across and `bt` the node's tangential-face row, all of the first node,
/// none past a side.
pub(super) fn nodes(
    ex: &Explicit,
    (a, b): (usize, usize),
    (bw, bm, b2, b1): (usize, usize, usize, usize),
    bt: usize,
    len: usize,
    out: &mut [f64],
) {
    by_buffers(len, out, |k0, m, buf| {
        // Along b every row moves with the node; along a none does.
        let (a, (b, bw, bm, b2, b1, bt)) = if ex.fr.component == 0 {
            (a + k0, (b, bw, bm, b2, b1, bt))
        } else {
            (a, (b + k0, bw + k0, bm + k0, b2 + k0, b1 + k0, bt + k0))
        };
        let rows = (bw, bm, b2, b1);
        by_scheme!(ex.conv, nodes_with(ex, (a, b), rows, bt, m, buf));
    });
}

/// [`nodes`] for the scheme `SCHEMES[C]`, `len` ≤ [`STRIP`] nodes into a buffer.
#[inline(never)]
fn nodes_with<const C: usize>(
    ex: &Explicit,
    (a, b): (usize, usize),
    (bw, bm, b2, b1): (usize, usize, usize, usize),
    bt: usize,
    len: usize,
    out: &mut [f64; STRIP],
) {
    let conv = SCHEMES[C];
    let Explicit { fr, inp, .. } = *ex;
    let u = inp.u_ext;
    let sl = |f, i| span(f, i, len);
    let (ftm, ftc) = (
        sl(inp.flux_tangential, fr.t(a - 1, bw)),
        sl(inp.flux_tangential, fr.t(a, bw)),
    );
    let (u2, um) = (sl(u, fr.n(a, b2)), sl(u, fr.n(a, bm)));
    let (uc, u1) = (sl(u, fr.n(a, bw)), sl(u, fr.n(a, b1)));
    let (wc, wm) = (sl(inp.w_ext, fr.t(a, bt)), sl(inp.w_ext, fr.t(a - 1, bt)));
    let ak = sl(inp.alpha_node, fr.k(a, b));
    let ex = Explicit { conv, ..*ex };
    for (k, out) in out[..len].iter_mut().enumerate() {
        let flux = 0.5 * (ftm[k] + ftc[k]);
        let (pos, neg) = ((u2[k], um[k], uc[k]), (u1[k], uc[k], um[k]));
        *out = ex.node_flux(flux, Some(pos), Some(neg), (wm[k], wc[k]), ak[k]);
    }
}

/// The outputs of a strip of predictor rows, entry k for its k-th row: a_P, the
/// right-hand side and the neighbour coefficients W, E, S, N.
type RowsOut = [[f64; STRIP]; 6];

/// The predictor rows of the `len` normal faces from (a, b) on, faces 1 ≤ a ≤ na − 2
/// with rows b ± 1 on both sides (whose indices the callers write); `kb1` is node row
/// b + 1 as stored for the first face.
#[inline(never)]
fn rows(asm: &Assembly, (a, b): (usize, usize), kb1: usize, len: usize, out: &mut RowsOut) {
    let (fr, inp, fc, fk) = (asm.fr, asm.inp, asm.fc, asm.fk);
    let sl = |f, i| span(f, i, len);
    let f = fr.n(a, b);
    let (al0, al1, al2) = (
        sl(inp.alpha_faces[0], f),
        sl(inp.alpha_faces[1], f),
        sl(inp.alpha_faces[2], f),
    );
    let (un, up, kk, us) = (
        sl(inp.u_now, f),
        sl(inp.u_prev, f),
        sl(inp.k, f),
        sl(inp.us, f),
    );
    let (pc, pw) = (sl(inp.p, fr.c(a, b)), sl(inp.p, fr.c(a - 1, b)));
    let (fcc, fcw) = (sl(fc, fr.c(a, b)), sl(fc, fr.c(a - 1, b)));
    let (fkn, fks) = (sl(fk, fr.k(a, kb1)), sl(fk, fr.k(a, b)));
    let (fnc, fne, fnw) = (
        sl(inp.flux_normal, f),
        sl(inp.flux_normal, fr.n(a + 1, b)),
        sl(inp.flux_normal, fr.n(a - 1, b)),
    );
    let (acc, acw) = (
        sl(inp.alpha_cell, fr.c(a, b)),
        sl(inp.alpha_cell, fr.c(a - 1, b)),
    );
    let (ftnw, ftnc) = (
        sl(inp.flux_tangential, fr.t(a - 1, kb1)),
        sl(inp.flux_tangential, fr.t(a, kb1)),
    );
    let (ftsw, ftsc) = (
        sl(inp.flux_tangential, fr.t(a - 1, b)),
        sl(inp.flux_tangential, fr.t(a, b)),
    );
    // The volume fraction at node row b + 1 itself (stored past a periodic seam too).
    let (akn, aks) = (
        sl(inp.alpha_node, fr.k(a, b + 1)),
        sl(inp.alpha_node, fr.k(a, b)),
    );
    let [ap, rhs, aw, ae, as_, an] = out;
    let (ap, rhs) = (&mut ap[..len], &mut rhs[..len]);
    let (aw, ae, as_, an) = (
        &mut aw[..len],
        &mut ae[..len],
        &mut as_[..len],
        &mut an[..len],
    );
    for k in 0..len {
        let v = RowValues {
            alpha: [al0[k], al1[k], al2[k]],
            u_now: un[k],
            u_prev: up[k],
            k: kk[k],
            u_solids: us[k],
            p: [pw[k], pc[k]],
            fc: [fcw[k], fcc[k]],
            fk: [fks[k], fkn[k]],
            flux_normal: [fnw[k], fnc[k], fne[k]],
            flux_south: [ftsw[k], ftsc[k]],
            flux_north: [ftnw[k], ftnc[k]],
            alpha_cell: [acw[k], acc[k]],
            alpha_node: [aks[k], akn[k]],
        };
        let t = asm.row_terms(&v);
        // The neighbours in the order of `Assembly::face`: east, west, north, south.
        let mut p = t.ap;
        let mut coefficient = [0.0; 4];
        for dir in [E, W, N, S] {
            let (to_ap, c) = inner_neighbour(t.outflow[dir], t.diffusion[dir]);
            p += to_ap;
            coefficient[dir] = c;
        }
        (aw[k], ae[k], as_[k], an[k]) = (
            coefficient[W],
            coefficient[E],
            coefficient[S],
            coefficient[N],
        );
        ap[k] = p;
        rhs[k] = t.rhs;
    }
}

/// The x component's inner faces 1 ≤ a ≤ na − 2 of face row b, whose rows b ± 1 are
/// `north` and `south`: strips along a, copied into the stencil's rows (which run
/// along a too); their neighbour indices too with `indices`.
pub(super) fn x_row(
    asm: &Assembly,
    st: &mut Stencil5,
    b: usize,
    kb1: usize,
    (north, south): (usize, usize),
    indices: bool,
) {
    let fr = asm.fr;
    debug_assert_eq!(fr.component, 0);
    let nua = fr.nua();
    let inner = fr.inner_faces();
    let mut a = inner.start;
    while a < inner.end {
        let len = (inner.end - a).min(STRIP);
        let mut buf = [[0.0; STRIP]; 6];
        rows(asm, (a, b), kb1, len, &mut buf);
        let first = a + nua * b;
        let range = first..first + len;
        st.ap[range.clone()].copy_from_slice(&buf[0][..len]);
        st.b[range.clone()].copy_from_slice(&buf[1][..len]);
        for d in 0..4 {
            st.anb[d][range.clone()].copy_from_slice(&buf[2 + d][..len]);
        }
        if indices {
            for (k, row) in range.enumerate() {
                st.nb[W][row] = (row - 1) as u32;
                st.nb[E][row] = (row + 1) as u32;
                st.nb[S][row] = (a + k + nua * south) as u32;
                st.nb[N][row] = (a + k + nua * north) as u32;
            }
        }
        a += len;
    }
}

/// How many faces along a the y component's strips take side by side: their rows are
/// then written to the stencil a run of this many adjacent rows at a time, rather than
/// one row a stencil row apart (`nua` entries) at a time.
const COLUMNS: usize = 8;

/// The y component's rows of the inner faces `faces` (within 1 ≤ a ≤ na − 2) for the
/// face rows 1 ≤ b ≤ nb − 2: strips along b, [`COLUMNS`] faces side by side, computed
/// into buffers and written to the stencil's rows a + nua b; their neighbour indices
/// too with `indices`.
pub(super) fn y_columns(
    asm: &Assembly,
    st: &mut Stencil5,
    faces: std::ops::Range<usize>,
    indices: bool,
) {
    let fr = asm.fr;
    debug_assert_eq!(fr.component, 1);
    let nua = fr.nua();
    let end_b = fr.n_across.saturating_sub(1);
    let mut buf = [[[0.0; STRIP]; 6]; COLUMNS];
    for a0 in faces.clone().step_by(COLUMNS) {
        let width = (faces.end - a0).min(COLUMNS);
        let mut start = 1;
        while start < end_b {
            let len = (end_b - start).min(STRIP);
            for (j, buf) in buf[..width].iter_mut().enumerate() {
                rows(asm, (a0 + j, start), start + 1, len, buf);
            }
            for k in 0..len {
                let first = a0 + nua * (start + k);
                for (j, buf) in buf[..width].iter().enumerate() {
                    let row = first + j;
                    st.ap[row] = buf[0][k];
                    st.b[row] = buf[1][k];
                    for d in 0..4 {
                        st.anb[d][row] = buf[2 + d][k];
                    }
                }
                if indices {
                    for row in first..first + width {
                        st.nb[W][row] = (row - 1) as u32;
                        st.nb[E][row] = (row + 1) as u32;
                        st.nb[S][row] = (row - nua) as u32;
                        st.nb[N][row] = (row + nua) as u32;
                    }
                }
            }
            start += len;
        }
    }
}
