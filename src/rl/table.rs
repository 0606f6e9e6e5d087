//! The Q-table's rows in a compact form, within a stated bound on their memory.
//!
//! A row holds only the options of its state that were updated (or that a save gave a
//! value): the bit set of those options and, for each in option order, its Q-value and
//! its count of updates in 12 bytes. A state met in a room of 12 things but left by two
//! options so takes some 72 bytes (the hash map's slot and the two cells) where a row of
//! every option took 184.
//!
//! The rows are counted at [`ROW_BYTES`] a state and [`CELL_BYTES`] an option; when a
//! new row or option would take the table over its bound, the least useful rows go first,
//! down to seven eighths of the bound (so that the cost of choosing them is shared by
//! many updates): the least updated states, ties broken by the smaller key. The choice
//! depends only on the rows, which a save keeps, so a resumed session drops the same rows
//! as one never stopped. A dropped state is met again as new: its options start from the
//! initial value, as if never tried.

use rustc_hash::FxHashMap;

/// Bytes a state's row is counted at: its key (16), its slot (bit set and pointer to its
/// cells, 24), the map's control byte and its spare room (the map is at most 7/8 full).
pub const ROW_BYTES: usize = 48;
/// Bytes an option of a row is counted at: its value, its count and the allocator's
/// rounding of the row's cells.
pub const CELL_BYTES: usize = 16;

/// An option's Q-value (its bits in two words, so that a cell takes 12 bytes) and its
/// count of updates.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Cell {
    q: [u32; 2],
    visits: u32,
}

impl Cell {
    fn new(q: f64, visits: u32) -> Cell {
        let bits = q.to_bits();
        Cell {
            q: [(bits >> 32) as u32, bits as u32],
            visits,
        }
    }

    fn q(&self) -> f64 {
        f64::from_bits((u64::from(self.q[0]) << 32) | u64::from(self.q[1]))
    }
}

/// The options of one state that hold a value of their own: bit `i` of `options` for
/// option index `i`, and a cell for each set bit, in option order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Row {
    options: u16,
    cells: Box<[Cell]>,
}

impl Row {
    /// Where option `i`'s cell is, if it has one.
    fn slot(&self, i: usize) -> Option<usize> {
        (self.options & (1 << i) != 0)
            .then(|| (self.options & ((1 << i) - 1)).count_ones() as usize)
    }

    /// Option `i`'s value, `initial` if it has none of its own.
    pub fn value(&self, i: usize, initial: f64) -> f64 {
        self.slot(i).map_or(initial, |s| self.cells[s].q())
    }

    /// Option `i`'s count of updates.
    pub fn visits(&self, i: usize) -> u32 {
        self.slot(i).map_or(0, |s| self.cells[s].visits)
    }

    /// Updates of every option of the state.
    pub fn state_visits(&self) -> u32 {
        self.cells
            .iter()
            .fold(0u32, |n, c| n.saturating_add(c.visits))
    }

    /// (option index, value, updates) of each option with a cell, in option order.
    pub fn options(&self) -> impl Iterator<Item = (usize, f64, u32)> + '_ {
        let mut bits = self.options;
        self.cells.iter().map(move |c| {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            (i, c.q(), c.visits)
        })
    }

    /// Gives option `i` the value `q` and the count `visits`, adding its cell if it had
    /// none; true if it was added.
    pub fn set(&mut self, i: usize, q: f64, visits: u32) -> bool {
        if let Some(s) = self.slot(i) {
            self.cells[s] = Cell::new(q, visits);
            return false;
        }
        let at = (self.options & ((1 << i) - 1)).count_ones() as usize;
        let mut cells = std::mem::take(&mut self.cells).into_vec();
        cells.insert(at, Cell::new(q, visits));
        self.cells = cells.into_boxed_slice();
        self.options |= 1 << i;
        true
    }

    /// A row of the options `(index, value, updates)`, given in increasing index order.
    pub fn of(options: impl Iterator<Item = (usize, f64, u32)>) -> Row {
        let mut bits = 0u16;
        let cells: Vec<Cell> = options
            .map(|(i, q, visits)| {
                debug_assert!(bits >> i == 0, "options in increasing order");
                bits |= 1 << i;
                Cell::new(q, visits)
            })
            .collect();
        Row {
            options: bits,
            cells: cells.into_boxed_slice(),
        }
    }

    /// Options with a cell.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// No option has a cell.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    fn bytes(&self) -> usize {
        ROW_BYTES + self.cells.len() * CELL_BYTES
    }
}

/// A state's packed key as the map holds it: two words, high first, so that the slot
/// needs no 16-byte alignment and the words' order is the key's.
fn split(key: u128) -> [u64; 2] {
    [(key >> 64) as u64, key as u64]
}

fn join(k: [u64; 2]) -> u128 {
    (u128::from(k[0]) << 64) | u128::from(k[1])
}

/// The rows of a Q-table by state key, within `max_bytes` as counted above.
#[derive(Clone, Debug)]
pub struct Table {
    rows: FxHashMap<[u64; 2], Row>,
    /// Cells of every row.
    cells: usize,
    max_bytes: usize,
    /// Rows dropped to keep the bound since the table was made or resumed.
    dropped: u64,
}

impl Table {
    pub fn new(max_bytes: usize) -> Table {
        Table::with_capacity(max_bytes, 0)
    }

    /// A table with room for `rows` rows before its map grows.
    pub fn with_capacity(max_bytes: usize, rows: usize) -> Table {
        Table {
            rows: FxHashMap::with_capacity_and_hasher(rows, Default::default()),
            cells: 0,
            max_bytes,
            dropped: 0,
        }
    }

    pub fn get(&self, key: u128) -> Option<&Row> {
        self.rows.get(&split(key))
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// The bytes the rows are counted at.
    pub fn bytes(&self) -> usize {
        self.rows.len() * ROW_BYTES + self.cells * CELL_BYTES
    }

    pub fn max_bytes(&self) -> usize {
        self.max_bytes
    }

    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Bounds the table by `bytes` from now on, dropping rows at once if it is over.
    pub fn set_max_bytes(&mut self, bytes: usize) {
        self.max_bytes = bytes;
        if self.bytes() > bytes {
            self.make_room(None, 0);
        }
    }

    /// Adds a row read from a save (its key not yet in the table), without the bound:
    /// `set_max_bytes` applies it once every row is in.
    pub fn insert(&mut self, key: u128, row: Row) {
        self.cells += row.len();
        if let Some(old) = self.rows.insert(split(key), row) {
            self.cells -= old.len();
        }
    }

    /// Updates option `i` of the state `key` with `f(q, visits)`, the cell starting from
    /// `initial` and no updates when it has none; rows go first if the new row or cell
    /// would take the table over its bound (never the row of `key`).
    pub fn update(
        &mut self,
        key: u128,
        i: usize,
        initial: f64,
        f: impl FnOnce(f64, u32) -> (f64, u32),
    ) {
        let k = split(key);
        let grows = match self.rows.get(&k) {
            None => ROW_BYTES + CELL_BYTES,
            Some(r) if r.slot(i).is_none() => CELL_BYTES,
            Some(_) => 0,
        };
        if grows > 0 && self.bytes() + grows > self.max_bytes {
            self.make_room(Some(k), grows);
        }
        let row = self.rows.entry(k).or_default();
        let (q, visits) = f(row.value(i, initial), row.visits(i));
        if row.set(i, q, visits) {
            self.cells += 1;
        }
    }

    /// The rows sorted by key (as a save writes them).
    pub fn sorted(&self) -> Vec<(u128, &Row)> {
        let mut rows: Vec<_> = self.rows.iter().map(|(k, r)| (join(*k), r)).collect();
        rows.sort_unstable_by_key(|r| r.0);
        rows
    }

    /// Drops the least updated rows (ties: the smaller key first), never `keep`'s, until
    /// the table and `grows` more bytes fit in 7/8 of the bound. The rows' updates are
    /// first counted by bytes in classes of 0 to 255 updates (more count as 255), which
    /// finds the class where the cut falls; only the keys of that class are sorted.
    fn make_room(&mut self, keep: Option<[u64; 2]>, grows: usize) {
        let target = self.max_bytes / 8 * 7;
        let Some(need) = (self.bytes() + grows).checked_sub(target) else {
            return;
        };
        let class = |r: &Row| r.state_visits().min(255) as usize;
        let mut by_class = [0usize; 256];
        for (k, r) in &self.rows {
            if Some(*k) != keep {
                by_class[class(r)] += r.bytes();
            }
        }
        let mut freed = 0;
        let cut = by_class
            .iter()
            .position(|&b| {
                freed += b;
                freed >= need
            })
            .unwrap_or(255);
        let below: usize = by_class[..cut].iter().sum();
        let mut ties: Vec<([u64; 2], usize)> = self
            .rows
            .iter()
            .filter(|(k, r)| Some(**k) != keep && class(r) == cut)
            .map(|(k, r)| (*k, r.bytes()))
            .collect();
        ties.sort_unstable_by_key(|t| t.0);
        let mut still = need.saturating_sub(below);
        let last = ties
            .iter()
            .position(|&(_, b)| {
                still = still.saturating_sub(b);
                still == 0
            })
            .map_or([u64::MAX; 2], |p| ties[p].0);
        let before = self.rows.len();
        let mut cells = 0;
        self.rows.retain(|k, r| {
            let c = class(r);
            let drop = Some(*k) != keep && (c < cut || (c == cut && *k <= last));
            if drop {
                cells += r.len();
            }
            !drop
        });
        self.cells -= cells;
        self.dropped += (before - self.rows.len()) as u64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bump(t: &mut Table, key: u128, i: usize, times: u32) {
        for _ in 0..times {
            t.update(key, i, 0.0, |q, n| (q + 1.0, n + 1));
        }
    }

    #[test]
    fn a_row_holds_the_options_updated_in_option_order() {
        let mut r = Row::default();
        assert!(r.set(9, 2.5, 1));
        assert!(r.set(1, -0.25, 3));
        assert!(!r.set(9, 4.0, 2));
        assert_eq!(
            r.options().collect::<Vec<_>>(),
            vec![(1, -0.25, 3), (9, 4.0, 2)]
        );
        assert_eq!(r.value(5, 7.0), 7.0);
        assert_eq!(r.value(9, 7.0), 4.0);
        assert_eq!((r.visits(1), r.visits(0), r.state_visits()), (3, 0, 5));
        // a value keeps every bit
        let x = f64::from_bits(0x8000_0000_0000_0001);
        r.set(13, x, 0);
        assert_eq!(r.value(13, 0.0).to_bits(), x.to_bits());
    }

    #[test]
    fn beyond_the_bound_the_least_updated_rows_go_first_and_ties_by_key() {
        let max = 10 * (ROW_BYTES + CELL_BYTES);
        let mut t = Table::new(max);
        for key in 0..10u128 {
            bump(&mut t, key, 0, if key % 2 == 0 { 3 } else { 1 });
        }
        assert_eq!((t.len(), t.bytes(), t.dropped()), (10, max, 0));
        // the 11th row takes it over: down to 7/8 of the bound with it, so 3 rows go:
        // the least updated (odd keys, one update each), the smallest keys first
        bump(&mut t, 100, 0, 1);
        assert!(t.bytes() <= max / 8 * 7, "{}", t.bytes());
        assert_eq!(t.dropped(), 3);
        let kept: Vec<u128> = t.sorted().iter().map(|r| r.0).collect();
        assert_eq!(kept, vec![0, 2, 4, 6, 7, 8, 9, 100]);
        // the row being updated is never the one dropped, however little it was updated
        let mut t = Table::new(2 * (ROW_BYTES + CELL_BYTES));
        bump(&mut t, 1, 0, 5);
        bump(&mut t, 2, 0, 5);
        bump(&mut t, 3, 0, 1);
        bump(&mut t, 3, 4, 1);
        assert!(t.get(3).is_some());
        assert!(t.bytes() <= t.max_bytes());
    }

    #[test]
    fn a_lower_bound_set_later_drops_at_once() {
        let mut t = Table::new(usize::MAX);
        for key in 0..100u128 {
            bump(&mut t, key, (key % 5) as usize, 1 + (key % 3) as u32);
        }
        let all = t.bytes();
        t.set_max_bytes(all / 2);
        assert!(t.bytes() <= all / 2 / 8 * 7);
        assert_eq!(t.len() as u64 + t.dropped(), 100);
        assert_eq!(t.cells, t.rows.values().map(Row::len).sum::<usize>());
    }
}
