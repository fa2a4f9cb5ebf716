//! A regular grid of heights with bilinear interpolation.
//!
//! The grid has `nx` points along x and `ny` along y, one `spacing` for both axes, and its first
//! point at `origin` = (x0, y0). Heights are stored row-major: the height of grid point (i, j),
//! at (x0 + i·spacing, y0 + j·spacing), is `heights[j * nx + i]` (rows run along x).
//!
//! Inside a cell the surface is the bilinear interpolant of the four corner heights:
//! continuous everywhere, with kinks only on grid lines. Along any horizontal straight line it is
//! a quadratic within each cell (the s² term comes from the cell's twist
//! z00 - z10 - z01 + z11), which [`Surface::section`] samples to a tolerance.
//!
//! **Outside the grid** coordinates are clamped to the boundary: the edge heights extend outward
//! unchanged, perpendicular to the edge (beyond a corner, the corner height). The gradient
//! component along a clamped axis is therefore zero there, consistent with that extension.

use super::nearest::{nearest_on_heightfield, piece_nearest, PiecePoint};
use super::section::{sweep, LineCursor, Piece, PieceSink, Profile};
use super::{SectionClosest, Surface};
use crate::error::{check_finite, check_positive, Result, SimError};

/// Default largest gap between the bilinear surface and the chords of its section, m.
///
/// 10 µm: under a hundredth of the robot's 1.3 mm static tire deflection (7.6 N at 6000 N/m),
/// so a contact computed on the chords would change the tire force by under 1 %. The wheel
/// contact does not use the chords: [`Surface::section_closest`] finds the exact nearest point
/// of the bilinear surface, so the tolerance only shapes the polyline of [`Surface::section`]
/// (plots, inspection, and the default `section_closest` of other surfaces).
pub const DEFAULT_SECTION_TOLERANCE: f64 = 1e-5;

/// Largest grid side accepted, points (so that index arithmetic in f64 stays exact).
const MAX_POINTS_PER_SIDE: usize = 1 << 20;

/// Largest number of grid points accepted (2 GiB of heights).
const MAX_POINTS: usize = 1 << 28;

fn check_shape(nx: usize, ny: usize) -> Result<()> {
    for (name, n) in [("nx", nx), ("ny", ny)] {
        if !(2..=MAX_POINTS_PER_SIDE).contains(&n) {
            return Err(SimError::invalid(
                name,
                n,
                format!("must lie in 2..={MAX_POINTS_PER_SIDE}"),
            ));
        }
    }
    if nx * ny > MAX_POINTS {
        return Err(SimError::invalid(
            "nx * ny",
            nx * ny,
            format!("must not exceed {MAX_POINTS}"),
        ));
    }
    Ok(())
}

/// A regular-grid heightfield (see the module docs for layout and interpolation).
#[derive(Debug, Clone, PartialEq)]
pub struct Heightfield {
    nx: usize,
    ny: usize,
    spacing: f64,
    x0: f64,
    y0: f64,
    heights: Vec<f64>,
    section_tolerance: f64,
    /// 1 / spacing (cell coordinates by multiplication in the hot path).
    inv_spacing: f64,
    /// Highest corner of each cell, `cell_max[j * (nx - 1) + i]`: the bilinear interpolant
    /// stays below it, which lets the contact skip cells out of reach unseen.
    cell_max: Vec<f64>,
    /// Bound on the surface's slope |∇z| over each block of [`SLOPE_BLOCK`]² cells,
    /// `block_slope[bj * blocks_x + bi]`: the nearest-point search uses it to cut its range.
    block_slope: Vec<f64>,
    blocks_x: usize,
    /// nx - 1 and ny - 1 as floats (the grid's extent in cell units).
    last_u: f64,
    last_v: f64,
}

/// Side of the blocks of cells over which [`Heightfield`] keeps a slope bound, cells.
const SLOPE_BLOCK: usize = 8;

/// The arrays of a heightfield that is no longer needed, to build the next one in
/// ([`Heightfield::into_storage`], [`super::midpoint::midpoint_displacement_in`]): a new
/// terrain per episode then reuses memory the process already touched instead of asking the
/// kernel for fresh, zeroed pages (a fifth of a 257² terrain's build time, measured).
#[derive(Debug, Clone, Default)]
pub struct GridStorage {
    pub(crate) heights: Vec<f64>,
    cell_max: Vec<f64>,
    block_slope: Vec<f64>,
}

/// Forms, in one pass over the cells, the highest corner of every cell (`cell_max`) and the
/// slope bound per block of [`SLOPE_BLOCK`]² cells (`block_slope`, see
/// [`Heightfield::slope_bound`]) into `store`'s arrays; returns the blocks per row.
fn bounds(nx: usize, ny: usize, z: &[f64], inv_spacing: f64, store: &mut GridStorage) -> usize {
    let cells = nx - 1;
    let bx = cells.div_ceil(SLOPE_BLOCK);
    let by = (ny - 1).div_ceil(SLOPE_BLOCK);
    let GridStorage {
        cell_max,
        block_slope,
        ..
    } = store;
    // (Every cell's maximum is written below: reused memory needs no clearing.)
    cell_max.truncate(cells * (ny - 1));
    cell_max.resize(cells * (ny - 1), 0.0);
    block_slope.clear();
    block_slope.resize(bx * by, 0.0);
    // One row of squared slopes.
    let mut row = vec![0.0; cells];
    for (j, maxima) in cell_max.chunks_exact_mut(cells).enumerate() {
        let (lo, hi) = (&z[j * nx..(j + 1) * nx], &z[(j + 1) * nx..(j + 2) * nx]);
        for (i, (m, g2)) in maxima.iter_mut().zip(row.iter_mut()).enumerate() {
            let (z00, z10, z01, z11) = (lo[i], lo[i + 1], hi[i], hi[i + 1]);
            *m = larger(larger(z00, z10), larger(z01, z11));
            // ∂z/∂x = ((z10 - z00)(1 - b) + (z11 - z01) b) / h and likewise ∂z/∂y: each
            // lies between its values on the cell's two edges.
            let gx = larger((z10 - z00).abs(), (z11 - z01).abs());
            let gy = larger((z01 - z00).abs(), (z11 - z10).abs());
            *g2 = gx * gx + gy * gy;
        }
        // The largest squared slope per block first: √ and the scaling are monotone, so the
        // root of the maximum is the maximum of the roots, bit for bit.
        let blocks = &mut block_slope[(j / SLOPE_BLOCK) * bx..(j / SLOPE_BLOCK + 1) * bx];
        for (b, chunk) in blocks.iter_mut().zip(row.chunks(SLOPE_BLOCK)) {
            for &g2 in chunk {
                *b = larger(*b, g2);
            }
        }
    }
    for b in block_slope.iter_mut() {
        *b = b.sqrt() * inv_spacing;
    }
    bx
}

/// The larger of two finite values: a single comparison, where `f64::max` also orders NaN
/// (the heights are checked finite before the bounds are formed).
#[inline(always)]
fn larger(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// Cell index, fraction within the cell, and 1.0 if the coordinate lay inside [0, n-1]
/// (0.0 if it was clamped). `inv_spacing` is 1 / spacing, `last` is n - 1 as a float.
#[inline(always)]
fn locate(v: f64, v0: f64, inv_spacing: f64, n: usize, last: f64) -> (usize, f64, f64) {
    let t = (v - v0) * inv_spacing;
    if t >= 0.0 && t <= last {
        // (Through i64: conversions between f64 and i64 are single instructions.)
        let i = (t as i64).min(n as i64 - 2);
        (i as usize, t - i as f64, 1.0)
    } else if t < 0.0 {
        (0, 0.0, 0.0)
    } else if t > last {
        (n - 2, 1.0, 0.0)
    } else {
        // NaN coordinate: a NaN height, not a made-up one.
        (0, f64::NAN, 1.0)
    }
}

impl Heightfield {
    /// A heightfield from its heights (row-major, `heights[j * nx + i]`).
    ///
    /// Needs `nx, ny >= 2`, `heights.len() == nx * ny`, every height finite, `spacing > 0` and a
    /// finite origin; errors name the field and value.
    pub fn new(
        nx: usize,
        ny: usize,
        spacing: f64,
        origin: [f64; 2],
        heights: Vec<f64>,
    ) -> Result<Self> {
        Self::new_in(nx, ny, spacing, origin, heights, GridStorage::default())
    }

    /// [`Heightfield::new`] with its bounds formed in `storage`'s arrays (its heights are not
    /// used: `heights` are).
    pub fn new_in(
        nx: usize,
        ny: usize,
        spacing: f64,
        origin: [f64; 2],
        heights: Vec<f64>,
        mut storage: GridStorage,
    ) -> Result<Self> {
        check_shape(nx, ny)?;
        check_positive("spacing", spacing)?;
        check_finite("origin[0]", origin[0])?;
        check_finite("origin[1]", origin[1])?;
        if heights.len() != nx * ny {
            return Err(SimError::invalid(
                "heights",
                format!("{} values", heights.len()),
                format!("must hold nx * ny = {nx} * {ny} = {} values", nx * ny),
            ));
        }
        // (A fold without early exit, which vectorises; the position only on failure.)
        if !heights.iter().fold(true, |ok, h| ok & h.is_finite()) {
            let k = heights.iter().position(|h| !h.is_finite()).unwrap_or(0);
            return Err(SimError::invalid(
                format!("heights[{k}] (i = {}, j = {})", k % nx, k / nx),
                heights[k],
                "must be finite",
            ));
        }
        let blocks_x = bounds(nx, ny, &heights, 1.0 / spacing, &mut storage);
        Ok(Self {
            nx,
            ny,
            spacing,
            x0: origin[0],
            y0: origin[1],
            cell_max: storage.cell_max,
            block_slope: storage.block_slope,
            blocks_x,
            last_u: (nx - 1) as f64,
            last_v: (ny - 1) as f64,
            heights,
            section_tolerance: DEFAULT_SECTION_TOLERANCE,
            inv_spacing: 1.0 / spacing,
        })
    }

    /// A flat heightfield at height `z`.
    pub fn flat(nx: usize, ny: usize, spacing: f64, origin: [f64; 2], z: f64) -> Result<Self> {
        check_finite("z", z)?;
        check_shape(nx, ny)?;
        Self::new(nx, ny, spacing, origin, vec![z; nx * ny])
    }

    /// The same heightfield with another section tolerance (m, > 0; see
    /// `DEFAULT_SECTION_TOLERANCE`).
    pub fn with_section_tolerance(mut self, tolerance: f64) -> Result<Self> {
        check_positive("section_tolerance", tolerance)?;
        self.section_tolerance = tolerance;
        Ok(self)
    }

    /// Points along x.
    pub fn nx(&self) -> usize {
        self.nx
    }

    /// Points along y.
    pub fn ny(&self) -> usize {
        self.ny
    }

    /// Grid spacing, m (both axes).
    pub fn spacing(&self) -> f64 {
        self.spacing
    }

    /// World coordinates (x0, y0) of grid point (0, 0), m.
    pub fn origin(&self) -> [f64; 2] {
        [self.x0, self.y0]
    }

    /// World coordinates of the far corner, grid point (nx-1, ny-1), m.
    pub fn far_corner(&self) -> [f64; 2] {
        [
            self.x0 + (self.nx - 1) as f64 * self.spacing,
            self.y0 + (self.ny - 1) as f64 * self.spacing,
        ]
    }

    /// The largest gap between the surface and the chords of [`Surface::section`], m.
    pub fn section_tolerance(&self) -> f64 {
        self.section_tolerance
    }

    /// Heights, row-major (`heights()[j * nx + i]`).
    pub fn heights(&self) -> &[f64] {
        &self.heights
    }

    /// The same heightfield moved so that grid point (0, 0) is at `origin` (world, m; finite).
    pub fn with_origin(mut self, origin: [f64; 2]) -> Result<Self> {
        check_finite("origin[0]", origin[0])?;
        check_finite("origin[1]", origin[1])?;
        (self.x0, self.y0) = (origin[0], origin[1]);
        Ok(self)
    }

    /// Takes the heights out.
    pub fn into_heights(self) -> Vec<f64> {
        self.heights
    }

    /// Gives up the heightfield's arrays for the next one to be built in.
    pub fn into_storage(self) -> GridStorage {
        GridStorage {
            heights: self.heights,
            cell_max: self.cell_max,
            block_slope: self.block_slope,
        }
    }

    /// Height of grid point (i, j). Panics when out of range.
    #[inline]
    pub fn at(&self, i: usize, j: usize) -> f64 {
        assert!(
            i < self.nx && j < self.ny,
            "grid point ({i}, {j}) outside {} x {}",
            self.nx,
            self.ny
        );
        self.heights[j * self.nx + i]
    }

    #[inline(always)]
    fn corners(&self, i: usize, j: usize) -> (f64, f64, f64, f64) {
        let nx = self.nx;
        // (One range check for the four corners.)
        let z = &self.heights[j * nx + i..j * nx + i + nx + 2];
        (z[0], z[1], z[nx], z[nx + 1])
    }

    /// Height and gradient by bilinear interpolation (module docs: clamped outside).
    #[inline]
    pub fn height_gradient_at(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        let (i, u, inx) = locate(x, self.x0, self.inv_spacing, self.nx, self.last_u);
        let (j, v, iny) = locate(y, self.y0, self.inv_spacing, self.ny, self.last_v);
        let (z00, z10, z01, z11) = self.corners(i, j);
        let ax = z10 - z00;
        let bx = z11 - z01;
        let lo = z00 + u * ax;
        let hi = z01 + u * bx;
        let z = lo + v * (hi - lo);
        let gx = inx * (ax + v * (bx - ax)) * self.inv_spacing;
        let gy = iny * (hi - lo) * self.inv_spacing;
        (z, [gx, gy])
    }

    /// A bound on the slope |∇z| over the box [lo, hi] (world x, y; outside the grid the
    /// clamped surface is no steeper than the edge cells).
    #[inline]
    pub(crate) fn slope_bound(&self, lo: [f64; 2], hi: [f64; 2]) -> f64 {
        let ih = self.inv_spacing;
        // Cell indices, clamped to the grid (a NaN coordinate casts to 0).
        let cell = |v: f64, v0: f64, n: usize| {
            (((v - v0) * ih).max(0.0) as i64).min(n as i64 - 2) as usize
        };
        let (i0, i1) = (cell(lo[0], self.x0, self.nx), cell(hi[0], self.x0, self.nx));
        let (j0, j1) = (cell(lo[1], self.y0, self.ny), cell(hi[1], self.y0, self.ny));
        let mut g: f64 = 0.0;
        for bj in j0 / SLOPE_BLOCK..=j1 / SLOPE_BLOCK {
            let row = &self.block_slope[bj * self.blocks_x..(bj + 1) * self.blocks_x];
            for b in &row[i0 / SLOPE_BLOCK..=i1 / SLOPE_BLOCK] {
                g = g.max(*b);
            }
        }
        g
    }

    /// Height by bilinear interpolation (module docs: clamped outside).
    #[inline]
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        let (i, u, _) = locate(x, self.x0, self.inv_spacing, self.nx, self.last_u);
        let (j, v, _) = locate(y, self.y0, self.inv_spacing, self.ny, self.last_v);
        let (z00, z10, z01, z11) = self.corners(i, j);
        let lo = z00 + u * (z10 - z00);
        let hi = z01 + u * (z11 - z01);
        lo + v * (hi - lo)
    }
}

/// One axis of the cell-by-cell walk along u = w0 + s·dw (grid units): the cell index along
/// it and the s at which the line leaves that cell.
#[derive(Debug, Clone, Copy)]
struct Axis {
    /// Cell index and the same as a float.
    k: i64,
    kf: f64,
    /// s at which the line leaves the cell (+inf if never within the grid).
    exit: f64,
    w0: f64,
    inv: f64,
    /// +1, -1 or 0: the direction of travel; `edge` the offset (1 or 0) of the exit line.
    step: i64,
    edge: f64,
    last: i64,
}

impl Axis {
    /// The cell that the line enters at s0 (moving toward increasing s), for a coordinate
    /// w0 + s0·dw within [0, n - 1].
    #[inline(always)]
    fn new(w0: f64, dw: f64, s0: f64, n: usize) -> Self {
        let w = w0 + s0 * dw;
        // w >= 0 here, so truncation is the floor.
        let t = w as i64;
        let last = n as i64 - 2;
        let k = if dw < 0.0 && t as f64 == w { t - 1 } else { t }.clamp(0, last);
        let (step, edge) = if dw > 0.0 {
            (1, 1.0)
        } else if dw < 0.0 {
            (-1, 0.0)
        } else {
            (0, 0.0)
        };
        let mut a = Self {
            k,
            kf: k as f64,
            exit: f64::INFINITY,
            w0,
            inv: 1.0 / dw,
            step,
            edge,
            last,
        };
        if step != 0 {
            a.exit = (a.kf + edge - w0) * a.inv;
            while a.exit <= s0 {
                a.advance();
            }
        }
        a
    }

    /// Steps into the next cell; at the grid's edge the exit becomes +inf (the line ends there).
    #[inline(always)]
    fn advance(&mut self) {
        let k = self.k + self.step;
        if self.step == 0 || k < 0 || k > self.last {
            self.exit = f64::INFINITY;
            return;
        }
        self.k = k;
        self.kf = k as f64;
        self.exit = (self.kf + self.edge - self.w0) * self.inv;
    }
}

/// A cell's bilinear interpolant along a line: z(s) = z0 + k0·s + c·s², with the cell's
/// coefficients for the gradient (z = z00 + a·zx + b·(zy + tw·a) in cell coordinates a, b,
/// which are a0 + s·du and b0 + s·dv on the line).
#[derive(Debug, Clone, Copy)]
struct CellLine {
    zx: f64,
    zy: f64,
    tw: f64,
    a0: f64,
    b0: f64,
    z0: f64,
    k0: f64,
    c: f64,
}

impl CellLine {
    /// The piece of this cell on [sa, sb].
    #[inline(always)]
    fn piece(&self, sa: f64, sb: f64) -> Piece {
        let z = |s: f64| self.z0 + s * (self.k0 + self.c * s);
        Piece {
            sa,
            sb,
            ga: z(sa),
            gb: z(sb),
            c: self.c,
            k: self.k0 + self.c * (sa + sb),
        }
    }
}

impl Heightfield {
    /// Cell (i, j) along the line u = u0 + s·du, v = v0 + s·dv (grid units).
    #[inline(always)]
    fn cell_line(&self, i: i64, j: i64, [u0, v0]: [f64; 2], [du, dv]: [f64; 2]) -> CellLine {
        let (z00, z10, z01, z11) = self.corners(i as usize, j as usize);
        let (zx, zy) = (z10 - z00, z01 - z00);
        let tw = z11 - z10 - zy;
        let (a0, b0) = (u0 - i as f64, v0 - j as f64);
        CellLine {
            zx,
            zy,
            tw,
            a0,
            b0,
            z0: z00 + a0 * zx + b0 * (zy + tw * a0),
            k0: du * (zx + tw * b0) + dv * (zy + tw * a0),
            c: tw * du * dv,
        }
    }

    /// The slope bound of [`Heightfield::slope_bound`] over cells i0..=i1, j0..=j1 (clamped
    /// to the grid).
    #[inline(always)]
    fn slope_bound_cells(&self, i0: i64, i1: i64, j0: i64, j1: i64) -> f64 {
        let (ci, cj) = (self.nx as i64 - 2, self.ny as i64 - 2);
        let b = SLOPE_BLOCK as i64;
        let (bi0, bi1) = (i0.clamp(0, ci) / b, i1.clamp(0, ci) / b);
        let (bj0, bj1) = (j0.clamp(0, cj) / b, j1.clamp(0, cj) / b);
        let mut g: f64 = 0.0;
        for bj in bj0..=bj1 {
            let row = bj as usize * self.blocks_x;
            for bi in bi0..=bi1 {
                g = g.max(self.block_slope[row + bi as usize]);
            }
        }
        g
    }

    /// The exact nearest point to (0, zc) of the section along origin + s·dir, s in
    /// [-reach, reach], for a point above the surface on a line that stays in the grid:
    /// `None` when that does not hold (the caller takes the general sweep), else the result of
    /// [`super::Surface::section_closest`] with the surface gradient at the point.
    ///
    /// The search starts in the cell under the centre and walks outward only as far as the
    /// slope bound allows (see [`super::nearest::nearest_on_heightfield`]), skipping cells whose
    /// highest corner is out of reach.
    #[inline]
    pub(crate) fn nearest_lean(
        &self,
        o: [f64; 2],
        d: [f64; 2],
        reach: f64,
        zc: f64,
        bound: f64,
    ) -> Option<Option<SectionClosest>> {
        let ih = self.inv_spacing;
        let w0 = [(o[0] - self.x0) * ih, (o[1] - self.y0) * ih];
        let dw = [d[0] * ih, d[1] * ih];
        let (ru, rv) = (reach * dw[0].abs(), reach * dw[1].abs());
        let inside = w0[0] - ru >= 0.0
            && w0[0] + ru <= self.last_u
            && w0[1] - rv >= 0.0
            && w0[1] + rv <= self.last_v;
        if !inside {
            return None;
        }
        let (ci, cj) = (self.nx as i64 - 2, self.ny as i64 - 2);
        // (w >= 0 inside, so truncation is the floor.)
        let (i, j) = ((w0[0] as i64).min(ci), (w0[1] as i64).min(cj));
        let centre = self.cell_line(i, j, w0, dw);
        let h0 = zc - centre.z0;
        if h0.is_nan() || h0 <= 0.0 {
            return None;
        }
        // Every point nearer than h₀ lies within |s| < 2·h₀·G (nearest::nearest_on_heightfield);
        // margins of 1e-9 (relative) against rounding.
        let (ni, nj) = (ru as i64 + 1, rv as i64 + 1);
        let g = self.slope_bound_cells(i - ni, i + ni, j - nj, j + nj);
        let h = h0 * (1.0 + 1e-9);
        let cut = (2.0 * h * g * (1.0 + 1e-9)).min(reach);
        let mut best = bound.min(h);
        best *= best;
        let mut win: Option<(PiecePoint, CellLine)> = None;
        // The centre cell: a in [0, 1] and b in [0, 1] along the line.
        let inv = [1.0 / dw[0], 1.0 / dw[1]];
        let span = |a0: f64, dw: f64, inv: f64| {
            if dw > 0.0 {
                (-a0 * inv, (1.0 - a0) * inv)
            } else if dw < 0.0 {
                ((1.0 - a0) * inv, -a0 * inv)
            } else {
                (f64::NEG_INFINITY, f64::INFINITY)
            }
        };
        let (xa, xb) = span(centre.a0, dw[0], inv[0]);
        let (ya, yb) = span(centre.b0, dw[1], inv[1]);
        // (The centre cell is searched whole, within reach, so that it need not wait for the
        // slope bound; the walk beyond it stops at the cut.)
        let (sa, sb) = (xa.max(ya).max(-reach), xb.min(yb).min(reach));
        if let Some(p) = piece_nearest(&centre.piece(sa, sb), zc, best) {
            best = p.d2;
            win = Some((p, centre));
        }
        // Outward in both directions: each step enters the cell across the nearer grid line.
        let cells_x = self.nx - 1;
        for dirn in [1.0f64, -1.0] {
            let (mut ci_, mut cj_) = (i, j);
            let step = [
                if dw[0] * dirn > 0.0 { 1 } else { -1 },
                if dw[1] * dirn > 0.0 { 1 } else { -1 },
            ];
            let dexit = [inv[0].abs(), inv[1].abs()];
            // Exits measured outward (r = dirn·s >= 0).
            let (mut ex, mut ey, mut r) = if dirn > 0.0 {
                (xb, yb, sb)
            } else {
                (-xa, -ya, -sa)
            };
            while r < cut {
                if ex <= r {
                    ci_ += step[0];
                    ex += dexit[0];
                }
                if ey <= r {
                    cj_ += step[1];
                    ey += dexit[1];
                }
                if ci_ < 0 || ci_ > ci || cj_ < 0 || cj_ > cj {
                    break;
                }
                let r_end = ex.min(ey).min(cut);
                let gap = r;
                let top = self.cell_max[cj_ as usize * cells_x + ci_ as usize];
                let above = (zc - top).max(0.0);
                if gap * gap + above * above < best {
                    let cell = self.cell_line(ci_, cj_, w0, dw);
                    let (pa, pb) = if dirn > 0.0 { (r, r_end) } else { (-r_end, -r) };
                    if let Some(p) = piece_nearest(&cell.piece(pa, pb), zc, best) {
                        best = p.d2;
                        win = Some((p, cell));
                    }
                }
                r = r_end;
            }
        }
        Some(win.map(|(p, cell)| {
            let (a, b) = (cell.a0 + p.s * dw[0], cell.b0 + p.s * dw[1]);
            SectionClosest {
                s: p.s,
                z: p.z,
                dist2: p.d2,
                perp: [-p.slope, 1.0],
                below: false,
                gradient: Some([(cell.zx + cell.tw * b) * ih, (cell.zy + cell.tw * a) * ih]),
            }
        }))
    }
}

impl Profile for Heightfield {
    #[inline]
    fn profile_height(&self, x: f64, y: f64) -> f64 {
        self.height_at(x, y)
    }

    /// Walks the grid-line crossings; each piece lies in one cell (or one strip outside the
    /// grid), whose bilinear interpolant gives the ends, the slope and the s² term. A line that
    /// stays inside the grid takes a lean cell-by-cell walk; others the general one.
    #[inline]
    fn pieces<K: PieceSink>(&self, o: [f64; 2], d: [f64; 2], s0: f64, s1: f64, sink: &mut K) {
        let ih = self.inv_spacing;
        let (u0, v0) = ((o[0] - self.x0) * ih, (o[1] - self.y0) * ih);
        let (du, dv) = (d[0] * ih, d[1] * ih);
        let (ua, ub) = (u0 + s0 * du, u0 + s1 * du);
        let (va, vb) = (v0 + s0 * dv, v0 + s1 * dv);
        let inside = ua.min(ub) >= 0.0
            && ua.max(ub) <= self.last_u
            && va.min(vb) >= 0.0
            && va.max(vb) <= self.last_v;
        if inside {
            self.pieces_inside([u0, v0], [du, dv], s0, s1, sink);
        } else {
            self.pieces_general(o, d, s0, s1, sink);
        }
    }

    fn tolerance(&self) -> f64 {
        self.section_tolerance
    }
}

impl Heightfield {
    /// [`Profile::pieces`] for a line u = u0 + s·du, v = v0 + s·dv (grid units) that stays in
    /// the grid for s in [s0, s1].
    /// Cells whose highest corner the sink finds out of reach are skipped before their
    /// interpolant is formed.
    #[inline(always)]
    fn pieces_inside<K: PieceSink>(
        &self,
        [u0, v0]: [f64; 2],
        [du, dv]: [f64; 2],
        s0: f64,
        s1: f64,
        sink: &mut K,
    ) {
        let mut ax = Axis::new(u0, du, s0, self.nx);
        let mut ay = Axis::new(v0, dv, s0, self.ny);
        let cells_x = self.nx - 1;
        let mut sa = s0;
        loop {
            let sb = ax.exit.min(ay.exit).min(s1);
            let (i, j) = (ax.k as usize, ay.k as usize);
            if !sink.skip(sa, sb, f64::NEG_INFINITY, self.cell_max[j * cells_x + i]) {
                let (z00, z10, z01, z11) = self.corners(i, j);
                let (zx, zy) = (z10 - z00, z01 - z00);
                let tw = z11 - z10 - zy;
                // Cell coordinates at s = 0; z = z00 + a·zx + b·(zy + tw·a).
                let (a0, b0) = (u0 - ax.kf, v0 - ay.kf);
                let eval = |s: f64| {
                    let (a, b) = (a0 + s * du, b0 + s * dv);
                    z00 + a * zx + b * (zy + tw * a)
                };
                let sm = 0.5 * (sa + sb);
                let (am, bm) = (a0 + sm * du, b0 + sm * dv);
                sink.piece(Piece {
                    sa,
                    sb,
                    ga: eval(sa),
                    gb: eval(sb),
                    c: tw * du * dv,
                    k: du * (zx + tw * bm) + dv * (zy + tw * am),
                });
            }
            if sb >= s1 || sink.done(sb) {
                break;
            }
            while ax.exit <= sb {
                ax.advance();
            }
            while ay.exit <= sb {
                ay.advance();
            }
            sa = sb;
        }
    }

    /// [`Profile::pieces`] for any line: two cursors over the grid lines, each piece's cell
    /// located at its midpoint, clamped outside the grid.
    fn pieces_general<K: PieceSink>(
        &self,
        o: [f64; 2],
        d: [f64; 2],
        s0: f64,
        s1: f64,
        sink: &mut K,
    ) {
        let h = self.spacing;
        let ih = self.inv_spacing;
        let mut cx = LineCursor::new(o[0], d[0], s0, self.x0, h, self.nx);
        let mut cy = LineCursor::new(o[1], d[1], s0, self.y0, h, self.ny);
        let mut sa = s0;
        let mut ga = f64::NAN;
        loop {
            let sb = cx.next.min(cy.next).min(s1);
            let sm = 0.5 * (sa + sb);
            let (i, um, inx) = locate(o[0] + sm * d[0], self.x0, ih, self.nx, self.last_u);
            let (j, vm, iny) = locate(o[1] + sm * d[1], self.y0, ih, self.ny, self.last_v);
            let (z00, z10, z01, z11) = self.corners(i, j);
            let (xi, yj) = (self.x0 + i as f64 * h, self.y0 + j as f64 * h);
            // Inside the grid the cell coordinates move with s; on a clamped axis they stay.
            let eval = |s: f64| {
                let u = if inx > 0.0 {
                    (o[0] + s * d[0] - xi) * ih
                } else {
                    um
                };
                let v = if iny > 0.0 {
                    (o[1] + s * d[1] - yj) * ih
                } else {
                    vm
                };
                let lo = z00 + u * (z10 - z00);
                let hi = z01 + u * (z11 - z01);
                lo + v * (hi - lo)
            };
            if ga.is_nan() {
                ga = eval(sa);
            }
            let gb = eval(sb);
            // z = z00 + ax u + ay v + twist u v with u = u0 + s dir_x / h, v = v0 + s dir_y / h
            // on the axes that are not clamped.
            let (du, dv) = (inx * d[0] * ih, iny * d[1] * ih);
            let tw = z00 - z10 - z01 + z11;
            let c = tw * du * dv;
            let k = du * (z10 - z00 + tw * vm) + dv * (z01 - z00 + tw * um);
            sink.piece(Piece {
                sa,
                sb,
                ga,
                gb,
                c,
                k,
            });
            if sb >= s1 {
                break;
            }
            if cx.next <= sb {
                cx.seek(sb);
            }
            if cy.next <= sb {
                cy.seek(sb);
            }
            sa = sb;
            ga = gb;
        }
    }
}

impl Surface for Heightfield {
    /// None: its creases are edges of the contact's replay (`super::contact`).
    #[inline]
    fn sharp_features_within(&self, _x: f64, _y: f64, _reach: f64) -> bool {
        false
    }

    #[inline]
    fn height(&self, x: f64, y: f64) -> f64 {
        self.height_at(x, y)
    }

    #[inline]
    fn height_gradient(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        self.height_gradient_at(x, y)
    }

    /// Every crossing of a grid line (x = x0 + i·h or y = y0 + j·h, the boundary lines
    /// included) is a point; between crossings the quadratic is cut into the fewest equal chords
    /// that stay within [`Heightfield::section_tolerance`] (at most 32 per piece, so the
    /// tolerance may be exceeded where |c|·L² > 4·32²·tol, c the s² coefficient and L the
    /// piece's length).
    fn section(&self, origin: [f64; 2], dir: [f64; 2], s0: f64, s1: f64, out: &mut Vec<[f64; 2]>) {
        sweep(self, &[], origin, dir, s0, s1, out);
    }

    /// Exact: the nearest point of each bilinear piece (see [`Surface::section_closest`]).
    #[inline]
    fn section_closest(
        &self,
        origin: [f64; 2],
        dir: [f64; 2],
        reach: f64,
        zc: f64,
        bound: f64,
        _scratch: &mut Vec<[f64; 2]>,
    ) -> Option<SectionClosest> {
        nearest_on_heightfield(self, origin, dir, reach, zc, bound)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// z = 0.3 + 0.2 x - 0.1 y + 0.05 x y sampled on a grid: bilinear interpolation reproduces
    /// it exactly everywhere in the grid (it is bilinear), so every query has a closed form.
    fn bilinear_grid() -> (Heightfield, impl Fn(f64, f64) -> f64) {
        let f = |x: f64, y: f64| 0.3 + 0.2 * x - 0.1 * y + 0.05 * x * y;
        let (nx, ny, h, x0, y0) = (7, 5, 0.5, -1.0, 2.0);
        let mut z = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                z.push(f(x0 + i as f64 * h, y0 + j as f64 * h));
            }
        }
        (Heightfield::new(nx, ny, h, [x0, y0], z).unwrap(), f)
    }

    #[test]
    fn bilinear_function_is_reproduced_with_its_gradient() {
        let (hf, f) = bilinear_grid();
        for &(x, y) in &[
            (-1.0, 2.0),
            (0.13, 2.71),
            (1.99, 3.99),
            (0.5, 3.0),
            (-0.25, 2.5),
        ] {
            let (z, [gx, gy]) = hf.height_gradient(x, y);
            assert!((z - f(x, y)).abs() < 1e-12, "{x} {y}");
            assert!((hf.height(x, y) - z).abs() < 1e-15);
            assert!((gx - (0.2 + 0.05 * y)).abs() < 1e-12);
            assert!((gy - (-0.1 + 0.05 * x)).abs() < 1e-12);
        }
        assert_eq!(hf.far_corner(), [2.0, 4.0]);
    }

    #[test]
    fn grid_points_are_returned_exactly_and_height_is_continuous_across_cells() {
        let z: Vec<f64> = (0..20).map(|k| ((k * 37) % 11) as f64 * 0.01).collect();
        let hf = Heightfield::new(5, 4, 0.2, [1.0, -1.0], z).unwrap();
        for j in 0..4 {
            for i in 0..5 {
                let (x, y) = (1.0 + i as f64 * 0.2, -1.0 + j as f64 * 0.2);
                assert!((hf.height(x, y) - hf.at(i, j)).abs() < 1e-15);
            }
        }
        // Either side of a grid line.
        let e = 1e-9;
        for &(x, y) in &[(1.4, -0.93), (1.23, -0.6), (1.4, -0.6)] {
            let zs = [
                hf.height(x - e, y),
                hf.height(x + e, y),
                hf.height(x, y - e),
                hf.height(x, y + e),
            ];
            for z in zs {
                assert!((z - hf.height(x, y)).abs() < 1e-8);
            }
        }
    }

    #[test]
    fn outside_the_grid_edge_heights_extend_outward() {
        let (hf, f) = bilinear_grid();
        // West of the grid at y = 3.1: the height of (x0, 3.1); gradient along x zero.
        let (z, [gx, gy]) = hf.height_gradient(-7.0, 3.1);
        assert!((z - f(-1.0, 3.1)).abs() < 1e-12);
        assert_eq!(gx, 0.0);
        assert!((gy - (-0.1 - 0.05)).abs() < 1e-12);
        // North of the grid.
        let (z, [gx, gy]) = hf.height_gradient(0.7, 9.0);
        assert!((z - f(0.7, 4.0)).abs() < 1e-12);
        assert!((gx - (0.2 + 0.05 * 4.0)).abs() < 1e-12);
        assert_eq!(gy, 0.0);
        // Beyond a corner: the corner height, flat.
        let (z, g) = hf.height_gradient(10.0, -10.0);
        assert!((z - f(2.0, 2.0)).abs() < 1e-12);
        assert_eq!(g, [0.0, 0.0]);
        assert!(hf.height(f64::NAN, 3.0).is_nan());
    }

    #[test]
    fn bad_construction_names_the_field() {
        let err = Heightfield::new(3, 3, 0.1, [0.0, 0.0], vec![0.0; 8]).unwrap_err();
        assert!(err.to_string().contains("heights"), "{err}");
        let err = Heightfield::new(1, 3, 0.1, [0.0, 0.0], vec![0.0; 3]).unwrap_err();
        assert!(err.to_string().contains("`nx`"), "{err}");
        let err = Heightfield::new(2, 2, -0.1, [0.0, 0.0], vec![0.0; 4]).unwrap_err();
        assert!(
            err.to_string().contains("spacing") && err.to_string().contains("-0.1"),
            "{err}"
        );
        let mut z = vec![0.0; 6];
        z[4] = f64::INFINITY;
        let err = Heightfield::new(3, 2, 0.1, [0.0, 0.0], z).unwrap_err();
        assert!(
            err.to_string().contains("heights[4] (i = 1, j = 1)"),
            "{err}"
        );
        let err = Heightfield::flat(2, 2, 0.1, [0.0, 0.0], 0.0)
            .unwrap()
            .with_section_tolerance(0.0)
            .unwrap_err();
        assert!(err.to_string().contains("section_tolerance"), "{err}");
        let err = Heightfield::flat(2, 2, 0.1, [0.0, 0.0], 0.0)
            .unwrap()
            .with_origin([f64::NAN, 0.0])
            .unwrap_err();
        assert!(err.to_string().contains("origin[0]"), "{err}");
    }

    #[test]
    fn moving_the_origin_is_building_it_there() {
        let z: Vec<f64> = (0..20).map(|k| (k as f64 * 0.7).sin() * 0.1).collect();
        let built = Heightfield::new(5, 4, 0.25, [-1.5, 2.0], z.clone()).unwrap();
        let moved = Heightfield::new(5, 4, 0.25, [3.0, 3.0], z)
            .unwrap()
            .with_origin([-1.5, 2.0])
            .unwrap();
        assert_eq!(moved, built);
        assert_eq!(moved.height(-1.2, 2.3), built.height(-1.2, 2.3));
    }

    /// Linear interpolation of the polyline at s.
    fn polyline_at(pts: &[[f64; 2]], s: f64) -> f64 {
        for w in pts.windows(2) {
            if w[0][0] <= s && s <= w[1][0] && w[1][0] > w[0][0] {
                let f = (s - w[0][0]) / (w[1][0] - w[0][0]);
                return w[0][1] + f * (w[1][1] - w[0][1]);
            }
        }
        panic!("s = {s} outside the section");
    }

    #[test]
    fn section_holds_every_grid_crossing_and_meets_its_tolerance() {
        // A rough grid: twisted cells, so the section is curved between crossings.
        let (nx, ny, h) = (9, 9, 0.25);
        let z: Vec<f64> = (0..nx * ny)
            .map(|k| (((k * 7919) % 97) as f64 / 97.0 - 0.5) * 0.3)
            .collect();
        let tol = 1e-4;
        let hf = Heightfield::new(nx, ny, h, [0.0, 0.0], z)
            .unwrap()
            .with_section_tolerance(tol)
            .unwrap();
        let ang: f64 = 0.61;
        let dir = [ang.cos(), ang.sin()];
        let origin = [-0.3, 0.1];
        let (s0, s1) = (0.0, 2.6); // starts outside the grid and crosses many lines
        let mut pts = Vec::new();
        hf.section(origin, dir, s0, s1, &mut pts);
        assert_eq!(pts.first().unwrap()[0], s0);
        assert_eq!(pts.last().unwrap()[0], s1);
        assert!(
            pts.windows(2).all(|w| w[1][0] > w[0][0]),
            "strictly increasing s (no walls)"
        );
        // Every point is on the surface.
        for p in &pts {
            let z = hf.height(origin[0] + p[0] * dir[0], origin[1] + p[0] * dir[1]);
            assert!((p[1] - z).abs() < 1e-12);
        }
        // Every grid-line crossing in range is a point (computed independently).
        let mut crossings = Vec::new();
        for i in 0..nx {
            let s = (i as f64 * h - origin[0]) / dir[0];
            if s > s0 && s < s1 {
                crossings.push(s);
            }
        }
        for j in 0..ny {
            let s = (j as f64 * h - origin[1]) / dir[1];
            if s > s0 && s < s1 {
                crossings.push(s);
            }
        }
        assert!(crossings.len() >= 10);
        for c in crossings {
            assert!(
                pts.iter().any(|p| (p[0] - c).abs() < 1e-12),
                "crossing at {c} missing"
            );
        }
        // Dense check of the chords against the surface.
        let mut worst: f64 = 0.0;
        for k in 0..=5000 {
            let s = s0 + (s1 - s0) * k as f64 / 5000.0;
            let z = hf.height(origin[0] + s * dir[0], origin[1] + s * dir[1]);
            worst = worst.max((polyline_at(&pts, s) - z).abs());
        }
        assert!(worst <= tol * (1.0 + 1e-9), "worst chord gap {worst}");
        assert!(
            worst > 0.2 * tol,
            "the test surface should actually be curved ({worst})"
        );
        // Appends: a second call keeps the first section.
        let n = pts.len();
        hf.section(origin, dir, 0.0, 0.1, &mut pts);
        assert!(pts.len() > n);
    }

    use crate::terrain::testing::Polyline;

    /// Nearest distance from (0, zc) to the surface along the line by dense sampling of
    /// `height` and a golden-section polish around every local minimum of the samples.
    fn brute_nearest(hf: &Heightfield, o: [f64; 2], d: [f64; 2], reach: f64, zc: f64) -> f64 {
        let f = |s: f64| {
            let z = hf.height(o[0] + s * d[0], o[1] + s * d[1]);
            s * s + (z - zc) * (z - zc)
        };
        let n = 4000;
        let h = 2.0 * reach / n as f64;
        let fs: Vec<f64> = (0..=n).map(|k| f(-reach + k as f64 * h)).collect();
        let phi = 0.5 * (5f64.sqrt() - 1.0);
        let mut best = f64::INFINITY;
        for k in 0..=n {
            let left = if k > 0 { fs[k - 1] } else { f64::INFINITY };
            let right = if k < n { fs[k + 1] } else { f64::INFINITY };
            best = best.min(fs[k]);
            if fs[k] > left || fs[k] > right {
                continue;
            }
            let s = -reach + k as f64 * h;
            let (mut a, mut b) = ((s - h).max(-reach), (s + h).min(reach));
            for _ in 0..100 {
                let (x1, x2) = (b - phi * (b - a), a + phi * (b - a));
                if f(x1) < f(x2) {
                    b = x2;
                } else {
                    a = x1;
                }
            }
            best = best.min(f(0.5 * (a + b)));
        }
        best.sqrt()
    }

    #[test]
    fn section_closest_is_the_exact_nearest_point_of_the_bilinear_surface() {
        // Rough ground (cells twisted by up to centimetres, slopes up to ~1), centres inside
        // the grid and near or beyond its edges, any heading, above and under the surface.
        for (levels, amplitude) in [(5, 0.15), (6, 0.02)] {
            check_nearest_points(
                &crate::terrain::midpoint_displacement(levels, 2.5, 1.0, amplitude, 11).unwrap(),
            );
        }
    }

    fn check_nearest_points(hf: &Heightfield) {
        let poly = Polyline(hf);
        let mut state = 99u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (reach, bound) = (0.061, 0.061);
        let (mut touched, mut under, mut none) = (0, 0, 0);
        let mut buf = Vec::new();
        for _ in 0..1500 {
            let o = [-0.05 + 1.1 * next(), -0.05 + 1.1 * next()];
            let psi = std::f64::consts::TAU * next();
            let d = [psi.cos(), psi.sin()];
            let zc = hf.height(o[0], o[1]) - 0.01 + 0.09 * next();
            let want = brute_nearest(hf, o, d, reach, zc);
            let got = hf.section_closest(o, d, reach, zc, bound, &mut buf);
            let below = zc < hf.height(o[0], o[1]);
            let ctx = format!("o {o:?} d {d:?} zc {zc}: want {want}, got {got:?}");
            if below {
                under += 1;
                let q = got.expect(&ctx);
                assert!(q.below, "{ctx}");
                assert!((q.dist2.sqrt() - want).abs() < 1e-9, "{ctx}");
            } else if want < bound - 1e-9 {
                touched += 1;
                let q = got.expect(&ctx);
                assert!(!q.below, "{ctx}");
                assert!((q.dist2.sqrt() - want).abs() < 1e-9, "{ctx}");
                // The point is on the surface at the reported distance.
                let (x, y) = (o[0] + q.s * d[0], o[1] + q.s * d[1]);
                assert!((q.z - hf.height(x, y)).abs() < 1e-12, "{ctx}");
                assert!((q.s * q.s + (q.z - zc).powi(2) - q.dist2).abs() < 1e-15);
                // The gradient, when given, is that of a cell touching the point.
                if let Some(g) = q.gradient {
                    let e = 1e-9;
                    let ok = [-e, 0.0, e].iter().any(|t| {
                        let (_, h) = hf.height_gradient(x + t * d[0], y + t * d[1]);
                        (h[0] - g[0]).abs() < 1e-6 && (h[1] - g[1]).abs() < 1e-6
                    });
                    assert!(ok, "{ctx}: gradient {g:?}");
                }
                // The polyline of the default implementation is within its tolerance.
                let p = poly
                    .section_closest(o, d, reach, zc, bound, &mut buf)
                    .unwrap();
                assert!((p.dist2.sqrt() - want).abs() <= hf.section_tolerance() * 1.001);
            } else if want > bound + 1e-9 {
                none += 1;
                assert!(got.is_none(), "{ctx}");
            }
        }
        assert!(
            touched > 600 && under > 100 && none > 100,
            "{touched} {under} {none}"
        );
    }

    #[test]
    fn axis_aligned_section_is_exactly_piecewise_linear() {
        // Along x the bilinear surface is linear within each cell: only crossings appear.
        let (hf, f) = bilinear_grid();
        let mut pts = Vec::new();
        hf.section([-1.0, 2.3], [1.0, 0.0], 0.0, 3.0, &mut pts);
        let s: Vec<f64> = pts.iter().map(|p| p[0]).collect();
        assert_eq!(s.len(), 7);
        for (k, p) in pts.iter().enumerate() {
            assert!((p[0] - 0.5 * k as f64).abs() < 1e-12);
            assert!((p[1] - f(-1.0 + p[0], 2.3)).abs() < 1e-12);
        }
        let mut one = Vec::new();
        hf.section([0.0, 3.0], [0.0, 1.0], 0.2, 0.2, &mut one);
        assert_eq!(one.len(), 1);
        hf.section([0.0, 3.0], [0.0, 1.0], 0.3, 0.2, &mut one);
        assert_eq!(one.len(), 1, "empty range pushes nothing");
    }
}
