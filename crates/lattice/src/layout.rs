//! Where each node's populations are stored: the dense box, or only the fluid part of each row.
//!
//! Nodes keep their box numbering everywhere else (`x + nx (j + ny k)`: the masks, the force
//! field, the velocity the collision stores, every public index); only the population arrays
//! follow a [`NodeMap`]. Node x of row r (r = j + ny k) sits at storage index
//!
//! `base[r] + ((x - shift) mod nx)`,
//!
//! which is affine in x on each of the row's two pieces `shift .. nx` and `0 .. shift`.
//!
//! - **Dense** (`shift = 0`, `base[r] = nx r`): every node of the box, solid or not.
//! - **Compact**: the x axis is periodic, so a row's fluid nodes may be counted from any x. One
//!   `shift` for the whole lattice is chosen so that the rows' fluid nodes, counted from it, are
//!   as close together as possible (for a neck of length L in a periodic duct, the shift puts
//!   the neck at the end of each row: a row outside the neck's radius then holds one interval of
//!   `nx - L` fluid nodes instead of two pieces with a gap of L between them). Each row stores
//!   the interval from its first to its last fluid node, rows back to back; rows without fluid
//!   store nothing. Every fluid node then lies at a fixed offset from any fluid neighbour in the
//!   same pair of rows, so the kernel's per-row offsets and vector paths work unchanged, while
//!   the solid gaps that made every piece of a row restart 19 memory streams are gone.
//!
//! Each row's storage starts where its alignment modulo 16 values equals the dense layout's, so
//! the vector registers of a row fall on the same boundaries in both layouts (when nx is a
//! multiple of 16).

use serde::{Deserialize, Serialize};

/// Which population layout a lattice uses (the `fluid.layout` key).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// Compact when it stores at most [`COMPACT_BELOW`] of the box's nodes, else dense.
    #[default]
    Auto,
    Dense,
    Compact,
}

impl Layout {
    /// Whether this is the default, [`Layout::Auto`].
    pub fn is_auto(&self) -> bool {
        *self == Layout::Auto
    }
}

/// [`Layout::Auto`] takes the compact layout when it stores at most this fraction of the box's
/// nodes (the constriction of the paper's domain: 0.66; a square duct with one-node walls:
/// 0.92, where the dense layout's only waste is the all-solid rows, which cost nothing).
pub const COMPACT_BELOW: f64 = 0.9;

/// Alignment of a row's storage, in values (one or two cache lines).
const ALIGN: usize = 16;

/// Where the populations of each node sit (see the module docs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NodeMap {
    nx: usize,
    shift: usize,
    /// Per row: the storage index of x = shift (valid for rows with fluid).
    base: Vec<isize>,
    /// Storage length in nodes.
    len: usize,
    compact: bool,
    /// The compact layout's shift for this mask, in either layout.
    seam: usize,
}

impl NodeMap {
    /// The dense box: node n at n.
    pub fn dense(nx: usize, rows: usize) -> Self {
        NodeMap {
            nx,
            shift: 0,
            base: (0..rows).map(|r| (r * nx) as isize).collect(),
            len: nx * rows,
            compact: false,
            seam: 0,
        }
    }

    /// Only each row's fluid interval, counted from the best shift (`solid` in box order).
    pub fn compact(nx: usize, rows: usize, solid: &[bool]) -> Self {
        assert_eq!(solid.len(), nx * rows, "the mask covers the box");
        Self::compact_from(nx, rows, solid, best_shift(nx, rows, solid))
    }

    /// The compact layout counted from `shift`.
    fn compact_from(nx: usize, rows: usize, solid: &[bool], shift: usize) -> Self {
        let mut base = vec![0isize; rows];
        let mut cursor = 0usize;
        for (r, b) in base.iter_mut().enumerate() {
            let Some((a, e)) = extent(&solid[r * nx..(r + 1) * nx], shift) else {
                continue;
            };
            // Storage of x' = a congruent to the dense index of the same node (mod ALIGN).
            let dense = (r * nx + (a + shift) % nx) % ALIGN;
            let start = cursor + (dense + ALIGN - cursor % ALIGN) % ALIGN;
            *b = start as isize - a as isize;
            cursor = start + (e - a);
        }
        NodeMap {
            nx,
            shift,
            base,
            len: cursor,
            compact: true,
            seam: shift,
        }
    }

    /// The layout `choice` asks for on this mask.
    /// Either way the map knows the compact layout's shift ([`NodeMap::seam`]).
    pub fn choose(choice: Layout, nx: usize, rows: usize, solid: &[bool]) -> Self {
        assert_eq!(solid.len(), nx * rows, "the mask covers the box");
        let seam = best_shift(nx, rows, solid);
        let dense = || NodeMap {
            seam,
            ..Self::dense(nx, rows)
        };
        match choice {
            Layout::Dense => dense(),
            Layout::Compact => Self::compact_from(nx, rows, solid, seam),
            Layout::Auto => {
                let c = Self::compact_from(nx, rows, solid, seam);
                if (c.len as f64) <= COMPACT_BELOW * (nx * rows) as f64 {
                    c
                } else {
                    dense()
                }
            }
        }
    }

    /// Whether only the rows' fluid intervals are stored.
    pub fn is_compact(&self) -> bool {
        self.compact
    }
    /// Storage length in nodes (before the per-direction padding).
    pub fn len(&self) -> usize {
        self.len
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// The x where every row's storage starts (0 for the dense layout).
    pub fn shift(&self) -> usize {
        self.shift
    }
    /// The compact layout's shift for this mask, whichever layout the map is (0 for a map made
    /// by [`NodeMap::dense`] alone): the kernel forms its wall runs around it, so that both
    /// layouts do the same work node for node.
    pub fn seam(&self) -> usize {
        self.seam
    }
    /// The storage index of x = shift in `row` (meaningful for rows with fluid).
    #[inline]
    pub fn row_base(&self, row: usize) -> isize {
        self.base[row]
    }
    /// The storage index of node x of `row`, minus x: constant over the piece that holds x.
    #[inline]
    pub fn row_start(&self, row: usize, x: usize) -> isize {
        if x >= self.shift {
            self.base[row] - self.shift as isize
        } else {
            self.base[row] + (self.nx - self.shift) as isize
        }
    }
    /// The storage index of fluid node `node` (box numbering; for a solid node outside its
    /// row's interval the result is meaningless).
    #[inline]
    pub fn storage(&self, node: usize) -> usize {
        let (row, x) = (node / self.nx, node % self.nx);
        (self.row_start(row, x) + x as isize) as usize
    }
}

/// The interval `[a, e)` of x' = (x - shift) mod nx from the first to the last fluid node of a
/// row (`None` for a row without fluid).
fn extent(row: &[bool], shift: usize) -> Option<(usize, usize)> {
    let nx = row.len();
    let fluid = |xs: usize| !row[(xs + shift) % nx];
    let a = (0..nx).find(|&xs| fluid(xs))?;
    let e = (0..nx).rev().find(|&xs| fluid(xs)).map(|xs| xs + 1)?;
    Some((a, e))
}

/// The shift with the smallest total storage: tried are 0 and the x where most rows' fluid
/// starts after a solid node (a row's extent can only shrink where some row's fluid starts).
fn best_shift(nx: usize, rows: usize, solid: &[bool]) -> usize {
    let mut starts = vec![0usize; nx];
    for r in 0..rows {
        let row = &solid[r * nx..(r + 1) * nx];
        for x in 0..nx {
            if !row[x] && row[(x + nx - 1) % nx] {
                starts[x] += 1;
            }
        }
    }
    let mut cand: Vec<usize> = (0..nx).filter(|&x| starts[x] > 0).collect();
    cand.sort_by_key(|&x| std::cmp::Reverse(starts[x]));
    cand.truncate(8);
    cand.push(0);
    let total = |s: usize| -> usize {
        (0..rows)
            .filter_map(|r| extent(&solid[r * nx..(r + 1) * nx], s))
            .map(|(a, e)| e - a)
            .sum()
    };
    // Ties go to the smaller shift.
    cand.sort_unstable();
    cand.dedup();
    cand.into_iter().min_by_key(|&s| (total(s), s)).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A periodic row pair with a gap: the shift makes each row's fluid one interval.
    #[test]
    fn compact_map_joins_a_rows_pieces_and_keeps_fluid_nodes_apart() {
        let nx = 32;
        // Row 0: fluid everywhere; row 1: solid at 5..12; row 2: solid.
        let mut solid = vec![false; 3 * nx];
        solid[nx + 5..nx + 12].iter_mut().for_each(|s| *s = true);
        solid[2 * nx..].iter_mut().for_each(|s| *s = true);
        let m = NodeMap::compact(nx, 3, &solid);
        assert_eq!(m.shift(), 12);
        // Row 0: 32 nodes; row 1: 25 nodes, aligned like the dense index.
        let fluid: Vec<usize> = (0..3 * nx).filter(|&n| !solid[n]).collect();
        let mut at: Vec<usize> = fluid.iter().map(|&n| m.storage(n)).collect();
        assert!(at.iter().all(|&s| s < m.len()));
        for &n in &fluid {
            assert_eq!(m.storage(n) % ALIGN, n % ALIGN, "node {n}");
        }
        at.sort_unstable();
        at.dedup();
        assert_eq!(at.len(), fluid.len(), "distinct slots");
        assert!(m.len() < 2 * nx + ALIGN);
        // Within a piece, consecutive x are consecutive in storage; across x = nx - 1 -> 0
        // too, since the storage counts from the shift.
        assert_eq!(m.storage(nx + 13), m.storage(nx + 12) + 1);
        assert_eq!(m.storage(nx), m.storage(nx + 31) + 1);
        let d = NodeMap::dense(nx, 3);
        assert!((0..3 * nx).all(|n| d.storage(n) == n));
        assert_eq!(
            NodeMap::choose(Layout::Auto, nx, 3, &vec![false; 3 * nx]),
            d
        );
    }
}
