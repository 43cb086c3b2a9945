//! Plane geometry on `glam::Vec2` polygons and segments, exact enough for generated worlds.
//!
//! Orientation tests and areas are computed in `f64` so that near-collinear vertices of a
//! generated polygon do not flip a predicate; inputs and outputs stay `f32` like the rest of
//! the domain. Polygons are vertex lists, not closed (the last vertex connects to the first).

use glam::{DVec2, Vec2};

fn d(p: Vec2) -> DVec2 {
    p.as_dvec2()
}

/// Twice the signed area of the triangle `a, b, c` (> 0 counter-clockwise), in `f64`.
pub fn orient(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    (d(b) - d(a)).perp_dot(d(c) - d(a))
}

/// Signed area of a polygon: positive when its vertices go counter-clockwise.
pub fn signed_area(polygon: &[Vec2]) -> f64 {
    let n = polygon.len();
    (0..n)
        .map(|i| d(polygon[i]).perp_dot(d(polygon[(i + 1) % n])))
        .sum::<f64>()
        / 2.0
}

/// Whether the polygon's vertices go counter-clockwise (positive signed area).
pub fn is_counter_clockwise(polygon: &[Vec2]) -> bool {
    signed_area(polygon) > 0.0
}

/// The polygon's edges as `(start, end)` pairs, the last one closing the ring.
pub fn edges(polygon: &[Vec2]) -> impl Iterator<Item = (Vec2, Vec2)> + '_ {
    let n = polygon.len();
    (0..n).map(move |i| (polygon[i], polygon[(i + 1) % n]))
}

fn on_segment(a: Vec2, b: Vec2, p: Vec2) -> bool {
    let (a, b, p) = (d(a), d(b), d(p));
    p.x >= a.x.min(b.x) && p.x <= a.x.max(b.x) && p.y >= a.y.min(b.y) && p.y <= a.y.max(b.y)
}

/// Whether the closed segments `a0-a1` and `b0-b1` share at least one point (touching counts).
pub fn segments_intersect(a0: Vec2, a1: Vec2, b0: Vec2, b1: Vec2) -> bool {
    // Disjoint bounding boxes cannot share a point (exact, and most pairs of a polygon's edges
    // are rejected here: generating a 30-gon runs this millions of times).
    if a0.x.max(a1.x) < b0.x.min(b1.x)
        || b0.x.max(b1.x) < a0.x.min(a1.x)
        || a0.y.max(a1.y) < b0.y.min(b1.y)
        || b0.y.max(b1.y) < a0.y.min(a1.y)
    {
        return false;
    }
    let o1 = orient(a0, a1, b0);
    let o2 = orient(a0, a1, b1);
    let o3 = orient(b0, b1, a0);
    let o4 = orient(b0, b1, a1);
    if ((o1 > 0.0 && o2 < 0.0) || (o1 < 0.0 && o2 > 0.0))
        && ((o3 > 0.0 && o4 < 0.0) || (o3 < 0.0 && o4 > 0.0))
    {
        return true;
    }
    (o1 == 0.0 && on_segment(a0, a1, b0))
        || (o2 == 0.0 && on_segment(a0, a1, b1))
        || (o3 == 0.0 && on_segment(b0, b1, a0))
        || (o4 == 0.0 && on_segment(b0, b1, a1))
}

/// The first pair of edges `(i, j)` (edge `i` runs from vertex `i` to `i + 1`) that intersect
/// although they are not neighbours, or neighbours that overlap beyond their shared vertex.
pub fn first_self_intersection(polygon: &[Vec2]) -> Option<(usize, usize)> {
    let n = polygon.len();
    if n < 3 {
        return None;
    }
    for i in 0..n {
        let (a0, a1) = (polygon[i], polygon[(i + 1) % n]);
        if a0 == a1 {
            return Some((i, i));
        }
        for j in i + 1..n {
            let (b0, b1) = (polygon[j], polygon[(j + 1) % n]);
            let adjacent_after = j == i + 1;
            let adjacent_before = i == 0 && j == n - 1;
            if adjacent_after || adjacent_before {
                // Neighbours share one vertex; they are only bad if they fold back onto each
                // other (collinear and overlapping).
                let (shared, p, q) = if adjacent_after {
                    (a1, a0, b1)
                } else {
                    (a0, a1, b0)
                };
                if orient(shared, p, q) == 0.0 && (d(p) - d(shared)).dot(d(q) - d(shared)) > 0.0 {
                    return Some((i, j));
                }
                continue;
            }
            if segments_intersect(a0, a1, b0, b1) {
                return Some((i, j));
            }
        }
    }
    None
}

/// Whether the polygon has at least 3 vertices, non-zero area and no edges that cross or touch
/// other than neighbours at their shared vertex.
pub fn is_simple(polygon: &[Vec2]) -> bool {
    polygon.len() >= 3
        && signed_area(polygon).abs() > 1e-9
        && first_self_intersection(polygon).is_none()
}

/// The largest distance between two vertices (NaN if any vertex is NaN, as a size check
/// should then fail).
pub fn diameter(polygon: &[Vec2]) -> f32 {
    let mut largest = 0.0f32;
    for (i, a) in polygon.iter().enumerate() {
        for b in &polygon[i + 1..] {
            let d = a.distance(*b);
            if d.is_nan() {
                return f32::NAN;
            }
            largest = largest.max(d);
        }
    }
    largest
}

/// Whether a (simple) polygon is convex: every turn goes the same way.
pub fn polygon_is_convex(polygon: &[Vec2]) -> bool {
    let n = polygon.len();
    if n < 3 {
        return false;
    }
    let mut sign = 0.0f64;
    for i in 0..n {
        let o = orient(polygon[i], polygon[(i + 1) % n], polygon[(i + 2) % n]);
        if o != 0.0 {
            if sign == 0.0 {
                sign = o.signum();
            } else if o.signum() != sign {
                return false;
            }
        }
    }
    true
}

/// Whether `p` is strictly inside the polygon (even-odd rule; boundary points may go either way).
pub fn point_in_polygon(p: Vec2, polygon: &[Vec2]) -> bool {
    let (px, py) = (p.x as f64, p.y as f64);
    let mut inside = false;
    for (a, b) in edges(polygon) {
        let (a, b) = (d(a), d(b));
        if (a.y > py) != (b.y > py) {
            let x = a.x + (py - a.y) / (b.y - a.y) * (b.x - a.x);
            if px < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// The point of segment `a-b` closest to `p`.
pub fn closest_point_on_segment(p: Vec2, a: Vec2, b: Vec2) -> Vec2 {
    let ab = b - a;
    let len2 = ab.length_squared();
    if len2 <= 0.0 {
        return a;
    }
    let t = ((p - a).dot(ab) / len2).clamp(0.0, 1.0);
    a + ab * t
}

/// Distance from `p` to segment `a-b`.
pub fn distance_to_segment(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    p.distance(closest_point_on_segment(p, a, b))
}

/// Distance from `p` to the polygon's boundary (inside or outside alike).
pub fn distance_to_boundary(p: Vec2, polygon: &[Vec2]) -> f32 {
    edges(polygon)
        .map(|(a, b)| distance_to_segment(p, a, b))
        .fold(f32::INFINITY, f32::min)
}

/// Whether the disc (`center`, `radius`) lies inside the polygon, clear of every wall by `margin`.
pub fn disc_inside_polygon(center: Vec2, radius: f32, polygon: &[Vec2], margin: f32) -> bool {
    point_in_polygon(center, polygon) && distance_to_boundary(center, polygon) >= radius + margin
}

/// Whether the segment `a-b` passes within `radius` of `center` (touching counts).
pub fn segment_intersects_circle(a: Vec2, b: Vec2, center: Vec2, radius: f32) -> bool {
    distance_to_segment(center, a, b) <= radius
}

/// The smallest `t >= 0` with `|origin + t dir - center| = radius` when the ray starts outside the
/// circle; `Some(0)` when it starts inside. `dir` need not be unit length (then `t` is in units of
/// `|dir|`). `None` for a miss.
pub fn ray_circle(origin: Vec2, dir: Vec2, center: Vec2, radius: f32) -> Option<f32> {
    let m = origin - center;
    let c = m.length_squared() - radius * radius;
    if c <= 0.0 {
        return Some(0.0);
    }
    let a = dir.length_squared();
    let b = m.dot(dir);
    if b >= 0.0 || a <= 0.0 {
        return None;
    }
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    Some((-b - disc.sqrt()) / a)
}

/// The `t >= 0` at which the ray `origin + t dir` crosses segment `a-b`, if it does.
pub fn ray_segment(origin: Vec2, dir: Vec2, a: Vec2, b: Vec2) -> Option<f32> {
    let (o, r, a, b) = (d(origin), d(dir), d(a), d(b));
    let s = b - a;
    let denom = r.perp_dot(s);
    if denom == 0.0 {
        return None;
    }
    let ao = a - o;
    let t = ao.perp_dot(s) / denom;
    let u = ao.perp_dot(r) / denom;
    if t >= 0.0 && (0.0..=1.0).contains(&u) {
        Some(t as f32)
    } else {
        None
    }
}

/// Least distance between segments `a0-a1` and `b0-b1` (0 when they intersect).
pub fn segment_segment_distance(a0: Vec2, a1: Vec2, b0: Vec2, b1: Vec2) -> f32 {
    if segments_intersect(a0, a1, b0, b1) {
        return 0.0;
    }
    distance_to_segment(a0, b0, b1)
        .min(distance_to_segment(a1, b0, b1))
        .min(distance_to_segment(b0, a0, a1))
        .min(distance_to_segment(b1, a0, a1))
}

/// Whether a disc of `radius` swept from `from` to `to` stays inside the polygon without
/// touching any wall.
///
/// Every obstacle step of every rollout asks this of every wall, so walls clearly farther than
/// `radius` from the sweep are passed without the exact distance. Two lower bounds on the
/// distance decide that: the gap between the bounding boxes, and the distance from the sweep's
/// midpoint to the wall's line less half the sweep (its L1 length bounds the Euclidean one).
/// [`rounding_slack`] covers the rounding of [`segment_segment_distance`], so the answer is
/// the exact test's.
pub fn swept_disc_clear_of_walls(from: Vec2, to: Vec2, radius: f32, polygon: &[Vec2]) -> bool {
    let (lo, hi) = (from.min(to), from.max(to));
    let mid = (d(from) + d(to)) / 2.0;
    let half = (d(to) - d(from)).abs().element_sum() / 2.0;
    point_in_polygon(to, polygon)
        && edges(polygon).all(|(a, b)| {
            let (a_lo, a_hi) = (a.min(b), a.max(b));
            let slack = rounding_slack(lo.abs().max(hi.abs()).max(a_lo.abs().max(a_hi.abs())));
            let reach = radius + slack;
            let box_gap = (a_lo - hi).max(lo - a_hi).max_element();
            if box_gap > reach {
                return true;
            }
            let (ab, am) = (d(b) - d(a), mid - d(a));
            let line_reach = f64::from(reach) + half;
            let cross = ab.perp_dot(am);
            if cross * cross > line_reach * line_reach * ab.length_squared() {
                return true;
            }
            segment_segment_distance(from, to, a, b) >= radius
        })
}

/// A point inside a polygon with its distance to the nearest wall, computed once: a disc swept
/// near the point needs no test per wall while the point's distance, less the sweep's farthest
/// end from the point (the triangle inequality), exceeds the radius by [`rounding_slack`]. A disc
/// walking in the open re-uses one for many steps.
#[derive(Debug, Clone, Copy)]
pub struct Clearance {
    /// The point.
    pub at: Vec2,
    /// Its distance to the nearest wall, rounded down; 0 (certifying nothing) outside the polygon.
    distance: f64,
    /// The largest coordinate of the polygon, for the slack.
    magnitude: f32,
}

impl Clearance {
    /// `at`'s distance to the walls of `polygon`.
    pub fn new(at: Vec2, polygon: &[Vec2]) -> Self {
        let p = d(at);
        let nearest = edges(polygon)
            .map(|(a, b)| {
                let (a, ab) = (d(a), d(b) - d(a));
                let len2 = ab.length_squared();
                let t = if len2 > 0.0 {
                    ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                p.distance(a + ab * t)
            })
            .fold(f64::INFINITY, f64::min);
        let magnitude = polygon
            .iter()
            .fold(0.0f32, |m, v| m.max(v.abs().max_element()));
        // The f64 distance is within a few ulps of the truth: rounded down with a wide margin.
        let below = nearest - 1e-9 * (1.0 + f64::from(magnitude));
        let inside = point_in_polygon(at, polygon) && below > 0.0;
        Self {
            at,
            distance: if inside { below } else { 0.0 },
            magnitude,
        }
    }

    /// Whether `swept_disc_clear_of_walls(from, to, radius, polygon)` is certainly `true` for
    /// the polygon this was computed in: `to` is then inside too, as no wall lies between.
    pub fn certifies(&self, from: Vec2, to: Vec2, radius: f32) -> bool {
        let at = d(self.at);
        let far2 = at.distance_squared(d(from)).max(at.distance_squared(d(to)));
        let magnitude = self.magnitude.max(from.abs().max(to.abs()).max_element());
        let reach = f64::from(radius) + f64::from(rounding_slack(Vec2::splat(magnitude)));
        let room = self.distance - reach;
        // 1e-9 covers the rounding of the squares.
        room > 0.0 && room * room > far2 * (1.0 + 1e-9) + 1e-12
    }

    /// Whether a clearance computed at `p` could certify a step of `reach` (radius plus step
    /// length) from there: the distance to the walls grows by at most the distance moved. Only
    /// decides whether computing a new one may pay, never an answer.
    pub fn may_pay_at(&self, p: Vec2, reach: f32) -> bool {
        self.distance + d(self.at).distance(d(p)) > f64::from(reach)
    }
}

/// A wall seen from a point `from`, for the segments that start there: whether such a segment
/// certainly keeps `reach` from the wall, as [`segment_segment_distance`] computes it, without
/// computing it. The bound is the segment's distance from the wall's line (below the distance
/// from the wall): when both ends lie on one side, the nearer end's. [`rounding_slack`] covers
/// the rounding, so a `true` is the exact test's answer; `false` means "compute it".
#[derive(Debug, Clone, Copy)]
pub struct WallFrom {
    /// The wall's ends.
    pub a: Vec2,
    /// See `a`.
    pub b: Vec2,
    ab: DVec2,
    /// `ab x (from - a)`: the signed distance of `from` from the line, times `|ab|`.
    cross_from: f64,
    /// `(reach + slack) |ab|`, in the units of `cross_from`.
    bound: f64,
}

impl WallFrom {
    /// The wall `a-b` from `from`, for `reach`; `magnitude` bounds every coordinate of the
    /// segments that will be asked about and of the wall.
    pub fn new(from: Vec2, a: Vec2, b: Vec2, reach: f32, magnitude: f32) -> Self {
        let ab = d(b) - d(a);
        let slack = rounding_slack(Vec2::splat(magnitude));
        Self {
            a,
            b,
            ab,
            cross_from: ab.perp_dot(d(from) - d(a)),
            bound: (f64::from(reach) + f64::from(slack)) * ab.length(),
        }
    }

    /// Whether `segment_segment_distance(from, to, a, b) >= reach` is certain.
    pub fn certainly_beyond(&self, to: Vec2) -> bool {
        let cross_to = self.ab.perp_dot(d(to) - d(self.a));
        (cross_to > 0.0) == (self.cross_from > 0.0)
            && self.cross_from.abs().min(cross_to.abs()) > self.bound
    }
}

/// How far below the true distance between two segments with coordinates up to `magnitude`
/// the computed [`segment_segment_distance`] (in `f32`), or a lower bound computed on the way,
/// can fall: a few ulps of the coordinates and of the length, with a wide margin.
fn rounding_slack(magnitude: Vec2) -> f32 {
    1e-4 * (1.0 + magnitude.max_element())
}

/// A square room of `side` metres with a corner at the origin, counter-clockwise: the tests'
/// boundary.
#[cfg(test)]
pub(crate) fn square_room(side: f32) -> Vec<Vec2> {
    vec![
        Vec2::ZERO,
        Vec2::new(side, 0.0),
        Vec2::new(side, side),
        Vec2::new(0.0, side),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f32, y: f32) -> Vec2 {
        Vec2::new(x, y)
    }

    fn square() -> Vec<Vec2> {
        square_room(2.0)
    }

    #[test]
    fn square_area_orientation_convexity() {
        let s = square();
        assert_eq!(signed_area(&s), 4.0);
        assert!(is_counter_clockwise(&s));
        assert!(polygon_is_convex(&s));
        assert!(is_simple(&s));
        let mut r = s.clone();
        r.reverse();
        assert_eq!(signed_area(&r), -4.0);
    }

    #[test]
    fn bow_tie_is_not_simple() {
        let bow = vec![v(0.0, 0.0), v(2.0, 2.0), v(2.0, 0.0), v(0.0, 2.0)];
        assert!(!is_simple(&bow));
        assert_eq!(first_self_intersection(&bow), Some((0, 2)));
    }

    #[test]
    fn folded_back_neighbours_are_not_simple() {
        let spike = vec![v(0.0, 0.0), v(2.0, 0.0), v(1.0, 0.0), v(1.0, 2.0)];
        assert!(!is_simple(&spike));
    }

    #[test]
    fn l_shape_is_simple_not_convex() {
        let l = vec![
            v(0.0, 0.0),
            v(2.0, 0.0),
            v(2.0, 1.0),
            v(1.0, 1.0),
            v(1.0, 2.0),
            v(0.0, 2.0),
        ];
        assert!(is_simple(&l));
        assert!(!polygon_is_convex(&l));
        assert!(point_in_polygon(v(0.5, 1.5), &l));
        assert!(!point_in_polygon(v(1.5, 1.5), &l));
        assert!((distance_to_boundary(v(0.5, 0.5), &l) - 0.5).abs() < 1e-6);
        assert!(disc_inside_polygon(v(0.5, 0.5), 0.4, &l, 0.05));
        assert!(!disc_inside_polygon(v(0.5, 0.5), 0.5, &l, 0.05));
    }

    #[test]
    fn segments() {
        assert!(segments_intersect(
            v(0.0, 0.0),
            v(2.0, 2.0),
            v(0.0, 2.0),
            v(2.0, 0.0)
        ));
        assert!(!segments_intersect(
            v(0.0, 0.0),
            v(1.0, 0.0),
            v(0.0, 1.0),
            v(1.0, 1.0)
        ));
        // Touching at an end point counts.
        assert!(segments_intersect(
            v(0.0, 0.0),
            v(1.0, 0.0),
            v(1.0, 0.0),
            v(1.0, 1.0)
        ));
        // Collinear, disjoint.
        assert!(!segments_intersect(
            v(0.0, 0.0),
            v(1.0, 0.0),
            v(2.0, 0.0),
            v(3.0, 0.0)
        ));
        assert!(segment_intersects_circle(
            v(-1.0, 0.5),
            v(1.0, 0.5),
            v(0.0, 0.0),
            0.6
        ));
        assert!(!segment_intersects_circle(
            v(-1.0, 0.5),
            v(1.0, 0.5),
            v(0.0, 0.0),
            0.4
        ));
    }

    #[test]
    fn rays() {
        let t = ray_circle(v(0.0, 0.0), v(1.0, 0.0), v(3.0, 0.0), 1.0).unwrap();
        assert!((t - 2.0).abs() < 1e-6);
        assert_eq!(
            ray_circle(v(0.0, 0.0), v(-1.0, 0.0), v(3.0, 0.0), 1.0),
            None
        );
        assert_eq!(ray_circle(v(0.0, 0.0), v(0.0, 1.0), v(3.0, 0.0), 1.0), None);
        assert_eq!(
            ray_circle(v(3.0, 0.5), v(0.0, 1.0), v(3.0, 0.0), 1.0),
            Some(0.0)
        );
        let t = ray_segment(v(0.0, 0.0), v(1.0, 0.0), v(2.0, -1.0), v(2.0, 1.0)).unwrap();
        assert!((t - 2.0).abs() < 1e-6);
        assert_eq!(
            ray_segment(v(0.0, 0.0), v(1.0, 0.0), v(2.0, 1.0), v(2.0, 3.0)),
            None
        );
    }

    #[test]
    fn swept_disc() {
        let s = square();
        assert!(swept_disc_clear_of_walls(v(0.5, 0.5), v(1.5, 0.5), 0.4, &s));
        assert!(!swept_disc_clear_of_walls(
            v(0.5, 0.5),
            v(1.8, 0.5),
            0.4,
            &s
        ));
        // Jumping over a wall is caught even though both ends are clear of it.
        assert!(!swept_disc_clear_of_walls(
            v(1.5, 1.0),
            v(2.5, 1.0),
            0.1,
            &s
        ));
        let d = segment_segment_distance(v(0.0, 0.0), v(1.0, 0.0), v(0.0, 1.0), v(1.0, 2.0));
        assert!((d - 1.0).abs() < 1e-6);
    }

    /// The sweep test by definition: the end inside, every wall at least `radius` away.
    fn exact_sweep_clear(from: Vec2, to: Vec2, radius: f32, polygon: &[Vec2]) -> bool {
        point_in_polygon(to, polygon)
            && edges(polygon).all(|(a, b)| segment_segment_distance(from, to, a, b) >= radius)
    }

    /// A star-shaped polygon of 3 to 12 corners, 1 m to 100 m across: `(scale, corners)`.
    fn random_star(rng: &mut rand_chacha::ChaCha8Rng) -> (f32, Vec<Vec2>) {
        use rand::Rng;
        let scale = rng.random_range(1.0f32..100.0);
        let sides = rng.random_range(3..13);
        let polygon = (0..sides)
            .map(|k| {
                let angle = k as f32 * std::f32::consts::TAU / sides as f32;
                Vec2::from_angle(angle) * scale * rng.random_range(0.5f32..1.0)
            })
            .collect();
        (scale, polygon)
    }

    /// The box-gap shortcut gives the exact test's answer: random sweeps in random polygons
    /// from 1 m to 100 m across, with radii at, just below and just above the exact distance to
    /// the nearest wall (where a too-small slack would flip the answer).
    #[test]
    fn swept_disc_shortcut_agrees_with_the_exact_distances() {
        use rand::Rng;
        let mut rng = crate::streams::world_stream(12, crate::streams::SWEEP);
        let (mut cases, mut clear) = (0, 0);
        for _ in 0..4000 {
            let (scale, polygon) = random_star(&mut rng);
            let from = Vec2::new(rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6)) * scale;
            let to =
                from + Vec2::from_angle(rng.random_range(0.0..6.3)) * rng.random_range(0.0..2.0);
            let nearest = edges(&polygon)
                .map(|(a, b)| segment_segment_distance(from, to, a, b))
                .fold(f32::INFINITY, f32::min);
            for radius in [
                nearest,
                nearest.next_down(),
                nearest.next_up(),
                nearest * 0.5,
                rng.random_range(0.0..scale),
            ] {
                let expected = exact_sweep_clear(from, to, radius, &polygon);
                assert_eq!(
                    swept_disc_clear_of_walls(from, to, radius, &polygon),
                    expected,
                    "from {from} to {to} radius {radius} in {polygon:?}"
                );
                cases += 1;
                clear += usize::from(expected);
            }
        }
        // Both answers occur often, so the comparison is not one-sided.
        assert!(
            clear > cases / 5 && clear < cases * 4 / 5,
            "{clear} of {cases}"
        );
    }

    /// A clearance never certifies a sweep the exact test rejects: random sweeps near random
    /// points of polygons from 1 m to 100 m across, with radii at, just below and just above
    /// the exact distance to the nearest wall (where a too-small slack would fail), and it
    /// certifies many of the sweeps that are clear.
    #[test]
    fn a_clearance_certifies_only_sweeps_the_exact_test_clears() {
        use rand::Rng;
        let mut rng = crate::streams::world_stream(14, crate::streams::SWEEP);
        let (mut certified, mut clear) = (0, 0);
        for _ in 0..4000 {
            let (scale, polygon) = random_star(&mut rng);
            let at = Vec2::new(rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6)) * scale;
            let clearance = Clearance::new(at, &polygon);
            let near = |rng: &mut rand_chacha::ChaCha8Rng, reach: f32| {
                at + Vec2::from_angle(rng.random_range(0.0..6.3)) * rng.random_range(0.0..reach)
            };
            let reach = rng.random_range(0.01..0.3 * scale);
            let (from, to) = (near(&mut rng, reach), near(&mut rng, reach));
            let nearest = edges(&polygon)
                .map(|(a, b)| segment_segment_distance(from, to, a, b))
                .fold(f32::INFINITY, f32::min);
            for radius in [
                nearest,
                nearest.next_down(),
                nearest.next_up(),
                nearest * 0.5,
                nearest * 0.1,
                rng.random_range(0.0..scale),
            ] {
                let expected = exact_sweep_clear(from, to, radius, &polygon);
                if clearance.certifies(from, to, radius) {
                    assert!(
                        expected,
                        "from {from} to {to} radius {radius} in {polygon:?}"
                    );
                    certified += 1;
                }
                clear += usize::from(expected);
            }
        }
        assert!(certified > clear / 4, "{certified} of {clear}");
        // Outside the polygon nothing is certified.
        let far = Clearance::new(v(5.0, 5.0), &square());
        assert!(!far.certifies(v(5.0, 5.0), v(5.0, 5.0), 0.0));
        let inside = Clearance::new(v(1.0, 1.0), &square());
        assert!(inside.certifies(v(1.0, 1.0), v(1.2, 1.0), 0.5));
        assert!(!inside.certifies(v(1.0, 1.0), v(1.2, 1.0), 0.8));
    }

    /// A wall seen from a point never certifies a reach the exact distance misses: random walls
    /// and moves at scales from 1 m to 100 m, reaches at, just below and just above the exact
    /// distance (where a too-small slack would fail), and the bound certifies many of the others.
    #[test]
    fn a_wall_from_a_point_certifies_only_reaches_the_exact_distance_keeps() {
        use rand::Rng;
        let mut rng = crate::streams::world_stream(13, crate::streams::SWEEP);
        let (mut cases, mut certified, mut beyond) = (0, 0, 0);
        for _ in 0..4000 {
            let scale = rng.random_range(1.0f32..100.0);
            let point = |rng: &mut rand_chacha::ChaCha8Rng| {
                Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)) * scale
            };
            let (a, b, from) = (point(&mut rng), point(&mut rng), point(&mut rng));
            let to =
                from + Vec2::from_angle(rng.random_range(0.0..6.3)) * rng.random_range(0.0..0.3);
            let exact = segment_segment_distance(from, to, a, b);
            for reach in [
                exact,
                exact.next_down(),
                exact.next_up(),
                exact * 0.5,
                rng.random_range(0.0..scale),
            ] {
                let magnitude = [a, b, from, to]
                    .iter()
                    .map(|p| p.abs().max_element())
                    .fold(0.0, f32::max);
                let wall = WallFrom::new(from, a, b, reach, magnitude);
                let keeps = exact >= reach;
                if wall.certainly_beyond(to) {
                    assert!(keeps, "from {from} to {to}, wall {a} {b}, reach {reach}");
                    certified += 1;
                }
                cases += 1;
                beyond += usize::from(keeps);
            }
        }
        assert!(certified > beyond / 3, "{certified} of {beyond} in {cases}");
    }
}
