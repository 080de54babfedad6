//! Cell list + Verlet list with a skin (workspace: rebuilt, never saved).
//!
//! The list is a half list in CSR form: row i holds the spheres j > i within R_i + R_j + skin,
//! sorted by j. Since body spheres sit after all grains and bodies do not interact, only grain
//! rows are non-empty. A reverse index lists, for every sphere, the pairs where it is the
//! second member, in pair order. The force pass sums a sphere's touching pairs in pair order
//! (reverse ones, then its row), an order that depends only on the set of touching pairs — not
//! on the skin, on when the list was built or on the thread count — so results are bitwise
//! reproducible.
//!
//! A build costs a few steps: a counting sort of the spheres into cells of side ≥ 2 R_max +
//! skin, a scan of the 27 cells around each grain into one flat array (buffers reused, no
//! allocation once warm), and a merge of each new row with the old one to carry the springs.

use crate::math::Vec3;

#[derive(Debug, Clone, Default)]
pub struct NeighborList {
    /// Row starts, length n + 1.
    pub start: Vec<u32>,
    /// Second member j of each pair.
    pub nbr: Vec<u32>,
    /// First member i of each pair.
    pub first: Vec<u32>,
    /// Reverse index: starts (length n + 1) and pair ids where the sphere is j.
    pub rev_start: Vec<u32>,
    pub rev_pair: Vec<u32>,
    /// Tangential springs, one per pair (empty when the system is frictionless).
    pub xi: Vec<Vec3>,
    /// Positions at the last build (displacement criterion).
    pub ref_pos: Vec<Vec3>,
    pub builds: u64,
    /// Buffers of the build, kept between builds.
    scratch: Scratch,
}

#[derive(Debug, Default)]
struct Scratch {
    cells: Vec<u32>,
    cell_start: Vec<u32>,
    items: Vec<u32>,
    fill: Vec<u32>,
    old_start: Vec<u32>,
    old_nbr: Vec<u32>,
    old_xi: Vec<Vec3>,
}

impl Clone for Scratch {
    /// Empty: a copied list (an engine clone) starts its own buffers at its next build.
    fn clone(&self) -> Self {
        Scratch::default()
    }
}

/// Geometry needed to build the list.
pub struct BuildInput<'a> {
    pub pos: &'a [Vec3],
    pub radius: &'a [f64],
    pub n_grains: usize,
    pub lx: f64,
    pub ly: f64,
    pub skin: f64,
    pub friction: bool,
}

const MAX_Z_CELLS: usize = 4096;
/// Candidates of one row kept on the stack before they go to the list.
const ROW_BUF: usize = 64;

/// Minimum image as selects (for screening: only the square of the result is used).
#[inline(always)]
fn wrap_select(dx: f64, l: f64) -> f64 {
    let up = if dx > 0.5 * l { l } else { 0.0 };
    let down = if dx < -0.5 * l { l } else { 0.0 };
    dx - up + down
}

impl NeighborList {
    pub fn n_pairs(&self) -> usize {
        self.nbr.len()
    }

    /// Rebuild from scratch, carrying the tangential history of pairs present in `self`.
    // One function (~145 lines, formatted): the build is one pass (cells, rows, springs carried
    // over) over buffers it reuses in place; its stages share those buffers.
    pub fn rebuild(&mut self, inp: &BuildInput) {
        let n = inp.pos.len();
        let ng = inp.n_grains;
        let rmax = inp.radius.iter().cloned().fold(0.0, f64::max);
        let cell = 2.0 * rmax + inp.skin;
        let nx = ((inp.lx / cell).floor() as usize).max(1);
        let ny = ((inp.ly / cell).floor() as usize).max(1);
        let (cx, cy) = (inp.lx / nx as f64, inp.ly / ny as f64);
        let (zlo, zhi) = inp
            .pos
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.z), b.max(p.z))
            });
        let nz = (((zhi - zlo) / cell).floor() as usize + 1).clamp(1, MAX_Z_CELLS);
        let cell_of = |p: &Vec3| -> u32 {
            let ix = ((p.x / cx) as usize).min(nx - 1);
            let iy = ((p.y / cy) as usize).min(ny - 1);
            // far-away grains share the top cell: still correct, as distances are checked
            let iz = (((p.z - zlo) / cell).max(0.0) as usize).min(nz - 1);
            ((iz * ny + iy) * nx + ix) as u32
        };
        let sc = &mut self.scratch;
        // counting sort of sphere ids by cell; ids stay ascending inside a cell
        let ncell = nx * ny * nz;
        sc.cells.clear();
        sc.cells.extend(inp.pos.iter().map(cell_of));
        sc.cell_start.clear();
        sc.cell_start.resize(ncell + 1, 0);
        for &c in &sc.cells {
            sc.cell_start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            sc.cell_start[c + 1] += sc.cell_start[c];
        }
        sc.fill.clear();
        sc.fill.extend_from_slice(&sc.cell_start[..ncell]);
        sc.items.clear();
        sc.items.resize(n, 0);
        for (i, &c) in sc.cells.iter().enumerate() {
            sc.items[sc.fill[c as usize] as usize] = i as u32;
            sc.fill[c as usize] += 1;
        }
        // keep the old list for the springs
        std::mem::swap(&mut self.start, &mut sc.old_start);
        std::mem::swap(&mut self.nbr, &mut sc.old_nbr);
        std::mem::swap(&mut self.xi, &mut sc.old_xi);
        let (start, nbr) = (&mut self.start, &mut self.nbr);
        start.clear();
        nbr.clear();
        let (lx, ly, skin) = (inp.lx, inp.ly, inp.skin);
        // with fewer than 3 cells along x or y the 27 neighbours repeat: visit each once
        let wrap_repeats = nx < 3 || ny < 3;
        let mut neigh = [0usize; 27];
        // rows only for grains: body spheres never pair with each other
        for i in 0..ng {
            start.push(nbr.len() as u32);
            let c = sc.cells[i] as usize;
            let (ix, iy, iz) = (c % nx, (c / nx) % ny, c / (nx * ny));
            let mut k = 0;
            for dz in -1i64..=1 {
                let jz = iz as i64 + dz;
                if jz < 0 || jz >= nz as i64 {
                    continue;
                }
                for dy in -1i64..=1 {
                    let jy = (iy as i64 + dy).rem_euclid(ny as i64) as usize;
                    for dx in -1i64..=1 {
                        let jx = (ix as i64 + dx).rem_euclid(nx as i64) as usize;
                        let id = (jz as usize * ny + jy) * nx + jx;
                        if !(wrap_repeats && neigh[..k].contains(&id)) {
                            neigh[k] = id;
                            k += 1;
                        }
                    }
                }
            }
            let (pi, ri) = (inp.pos[i], inp.radius[i]);
            let row0 = nbr.len();
            // branch-free screening (whether a candidate is kept is unpredictable): every
            // candidate is written, the count advances only for the kept ones
            let mut buf = [0u32; ROW_BUF];
            let mut m = 0;
            for &cid in &neigh[..k] {
                for &j in &sc.items[sc.cell_start[cid] as usize..sc.cell_start[cid + 1] as usize] {
                    let pj = inp.pos[j as usize];
                    let d = Vec3::new(
                        wrap_select(pi.x - pj.x, lx),
                        wrap_select(pi.y - pj.y, ly),
                        pi.z - pj.z,
                    );
                    let cut = ri + inp.radius[j as usize] + skin;
                    let keep = (j as usize > i) & (d.length_squared() < cut * cut);
                    buf[m] = j;
                    m += keep as usize;
                    if m == ROW_BUF {
                        nbr.extend_from_slice(&buf);
                        m = 0;
                    }
                }
            }
            nbr.extend_from_slice(&buf[..m]);
            nbr[row0..].sort_unstable();
        }
        while start.len() < n + 1 {
            start.push(nbr.len() as u32);
        }
        self.first.clear();
        for i in 0..ng {
            let len = (start[i + 1] - start[i]) as usize;
            self.first.extend(std::iter::repeat_n(i as u32, len));
        }
        self.xi.clear();
        if inp.friction {
            carry_history(
                start,
                nbr,
                &sc.old_start,
                &sc.old_nbr,
                &sc.old_xi,
                &mut self.xi,
            );
        }
        // reverse index (pairs where the sphere is j), in ascending pair id
        let rs = &mut self.rev_start;
        rs.clear();
        rs.resize(n + 1, 0);
        for &j in nbr.iter() {
            rs[j as usize + 1] += 1;
        }
        for s in 0..n {
            rs[s + 1] += rs[s];
        }
        sc.fill.clear();
        sc.fill.extend_from_slice(&rs[..n]);
        self.rev_pair.clear();
        self.rev_pair.resize(nbr.len(), 0);
        for (p, &j) in nbr.iter().enumerate() {
            self.rev_pair[sc.fill[j as usize] as usize] = p as u32;
            sc.fill[j as usize] += 1;
        }
        self.ref_pos.clear();
        self.ref_pos.extend_from_slice(inp.pos);
        self.builds += 1;
    }

    /// Pair id of (i, j), i < j, if listed.
    pub fn find(&self, i: usize, j: u32) -> Option<usize> {
        if i + 1 >= self.start.len() {
            return None;
        }
        let (a, b) = (self.start[i] as usize, self.start[i + 1] as usize);
        self.nbr[a..b].binary_search(&j).ok().map(|k| a + k)
    }
}

/// The springs of the new rows (`start`, `nbr`) from the old ones: each new row merged with the
/// old row of the same sphere (both sorted); new pairs get zero.
fn carry_history(
    start: &[u32],
    nbr: &[u32],
    old_start: &[u32],
    old_nbr: &[u32],
    old_xi: &[Vec3],
    xi: &mut Vec<Vec3>,
) {
    let old_rows = if old_xi.is_empty() {
        0
    } else {
        old_start.len().saturating_sub(1)
    };
    for i in 0..start.len() - 1 {
        let row = &nbr[start[i] as usize..start[i + 1] as usize];
        if i >= old_rows {
            xi.extend(std::iter::repeat_n(Vec3::ZERO, row.len()));
            continue;
        }
        let (a, b) = (old_start[i] as usize, old_start[i + 1] as usize);
        let (old, mut k) = (&old_nbr[a..b], 0);
        for &j in row {
            while k < old.len() && old[k] < j {
                k += 1;
            }
            xi.push(if k < old.len() && old[k] == j {
                old_xi[a + k]
            } else {
                Vec3::ZERO
            });
        }
    }
}
