//! Moving the pointer between the layout's positions by geometry, and placing the
//! positions' boxes in a screen area.

use ratatui::layout::Rect;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dir {
    Up,
    Down,
    Left,
    Right,
}

impl Dir {
    /// Unit vector in layout coordinates (y grows downwards, as on screen).
    fn vector(self) -> (f64, f64) {
        match self {
            Dir::Up => (0.0, -1.0),
            Dir::Down => (0.0, 1.0),
            Dir::Left => (-1.0, 0.0),
            Dir::Right => (1.0, 0.0),
        }
    }
}

/// The position the pointer moves to from `from` in direction `dir`: among the positions
/// ahead (a positive component along `dir`), the one nearest, where sideways offsets count
/// double so that a position straight ahead beats a nearer one off to the side. `None`
/// when nothing lies in that direction.
pub fn neighbour(points: &[(f64, f64)], from: usize, dir: Dir) -> Option<usize> {
    let (fx, fy) = *points.get(from)?;
    let (dx, dy) = dir.vector();
    points
        .iter()
        .enumerate()
        .filter(|&(i, _)| i != from)
        .filter_map(|(i, &(x, y))| {
            let (vx, vy) = (x - fx, y - fy);
            let along = vx * dx + vy * dy;
            let side = (vx * dy - vy * dx).abs();
            (along > 1e-9).then_some((i, along + 2.0 * side))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
        .map(|(i, _)| i)
}

/// Screen rectangles for boxes of `w` x `h` cells at the layout's points, scaled into
/// `area` with the room's proportions kept (a cell is about twice as tall as wide) and
/// centred. Every rectangle lies inside `area` (clipped when the area is smaller than a box).
pub fn place(points: &[(f64, f64)], area: Rect, w: u16, h: u16) -> Vec<Rect> {
    let w = w.min(area.width);
    let h = h.min(area.height);
    let (min_x, max_x) = span(points.iter().map(|p| p.0));
    let (min_y, max_y) = span(points.iter().map(|p| p.1));
    let free_x = f64::from(area.width - w);
    let free_y = f64::from(area.height - h);
    let (dx, dy) = (max_x - min_x, max_y - min_y);
    // cells per layout unit, across and down: the whole area, then the longer direction
    // shrunk towards the room's proportions (a cell is twice as tall as wide), but never
    // so far that neighbouring boxes overlap
    let full_x = if dx > 1e-9 { free_x / dx } else { 0.0 };
    let full_y = if dy > 1e-9 { free_y / dy } else { 0.0 };
    let (gap_x, gap_y) = (
        min_gap(points.iter().map(|p| p.0)),
        min_gap(points.iter().map(|p| p.1)),
    );
    let mut ux = full_x;
    let mut uy = full_y;
    if dx > 1e-9 && dy > 1e-9 {
        if ux > 2.0 * uy {
            ux = (2.0 * uy).max(f64::from(w + 1) / gap_x).min(full_x);
        } else {
            uy = (ux / 2.0).max(f64::from(h) / gap_y).min(full_y);
        }
    }
    let off_x = (free_x - dx * ux) / 2.0;
    let off_y = (free_y - dy * uy) / 2.0;
    points
        .iter()
        .map(|&(x, y)| Rect {
            x: area.x + ((off_x + (x - min_x) * ux).round().clamp(0.0, free_x)) as u16,
            y: area.y + ((off_y + (y - min_y) * uy).round().clamp(0.0, free_y)) as u16,
            width: w,
            height: h,
        })
        .collect()
}

/// The smallest positive difference between values (infinity when they are all equal).
fn min_gap(values: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    v.windows(2)
        .map(|p| p[1] - p[0])
        .filter(|&d| d > 1e-9)
        .fold(f64::INFINITY, f64::min)
}

fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

/// How many distinct values (rounded) the coordinates take: columns and rows of a grid.
pub fn distinct(values: impl Iterator<Item = f64>) -> usize {
    let mut v: Vec<i64> = values.map(|x| (x * 1000.0).round() as i64).collect();
    v.sort_unstable();
    v.dedup();
    v.len().max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The classic room: objects on the top row, baskets on the bottom row.
    fn classic() -> Vec<(f64, f64)> {
        vec![(0., 0.), (4., 0.), (8., 0.), (0., 4.), (4., 4.), (8., 4.)]
    }

    #[test]
    fn tui_pointer_moves_along_rows_and_columns() {
        let p = classic();
        assert_eq!(neighbour(&p, 0, Dir::Right), Some(1));
        assert_eq!(neighbour(&p, 1, Dir::Right), Some(2));
        assert_eq!(neighbour(&p, 2, Dir::Right), None);
        assert_eq!(neighbour(&p, 2, Dir::Left), Some(1));
        assert_eq!(neighbour(&p, 0, Dir::Left), None);
        assert_eq!(neighbour(&p, 1, Dir::Down), Some(4));
        assert_eq!(neighbour(&p, 4, Dir::Up), Some(1));
        assert_eq!(neighbour(&p, 3, Dir::Up), Some(0));
        assert_eq!(neighbour(&p, 0, Dir::Up), None);
    }

    #[test]
    fn tui_pointer_prefers_straight_ahead() {
        // From the origin going right: (5, 0) straight ahead beats (3, 2) off to the side.
        let p = vec![(0., 0.), (3., 2.), (5., 0.)];
        assert_eq!(neighbour(&p, 0, Dir::Right), Some(2));
        // Going down only (3, 2) lies ahead.
        assert_eq!(neighbour(&p, 0, Dir::Down), Some(1));
    }

    #[test]
    fn tui_every_position_reachable_in_random_rooms() {
        // Following arrows from any position reaches every other one (strongly connected)
        // for scattered points.
        let p = vec![
            (0., 0.),
            (7., 1.),
            (3., 5.),
            (9., 8.),
            (1., 9.),
            (5., 2.),
            (6., 6.),
            (2., 3.),
        ];
        for start in 0..p.len() {
            let mut seen = vec![false; p.len()];
            let mut stack = vec![start];
            while let Some(i) = stack.pop() {
                if std::mem::replace(&mut seen[i], true) {
                    continue;
                }
                for d in [Dir::Up, Dir::Down, Dir::Left, Dir::Right] {
                    if let Some(j) = neighbour(&p, i, d) {
                        stack.push(j);
                    }
                }
            }
            assert!(seen.iter().all(|&s| s), "from {start}: {seen:?}");
        }
    }

    #[test]
    fn tui_boxes_stay_inside_the_area() {
        let p = classic();
        let area = Rect::new(2, 3, 50, 12);
        let boxes = place(&p, area, 15, 5);
        // 35 columns and 7 rows to spread over: the rows bind (3.5 cells per unit), but
        // boxes 15 wide 4 units apart need 4 cells per unit across
        assert_eq!(boxes[0], Rect::new(4, 3, 15, 5));
        assert_eq!(boxes[5], Rect::new(36, 10, 15, 5));
        for pair in boxes.windows(2).take(2) {
            assert!(pair[1].x >= pair[0].right(), "boxes overlap: {pair:?}");
        }
        assert_eq!(boxes[1].x - boxes[0].x, boxes[2].x - boxes[1].x);
        assert_eq!(boxes[3].x, boxes[0].x);
        for r in place(&p, Rect::new(0, 0, 5, 2), 15, 5) {
            assert!(r.right() <= 5 && r.bottom() <= 2);
        }
        assert_eq!(distinct(p.iter().map(|q| q.0)), 3);
        assert_eq!(distinct(p.iter().map(|q| q.1)), 2);
    }
}
