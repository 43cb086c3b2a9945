//! The configuration-space obstacles of the agent's centre, as convex polygons.
//!
//! The agent's disc of radius `a` collides with a wall edge exactly when its centre is within
//! `a` of the segment, i.e. inside the union of the edge's rectangle (half-width `a`, either
//! side) and the discs of radius `a` around its two end vertices. It collides with an obstacle
//! disc of radius `r` exactly when its centre is inside the disc of radius `r + a`. Every disc is
//! replaced by the regular polygon of [`CIRCLE_SIDES`] sides that *circumscribes* it, so the
//! free space used for planning is a subset of the true one (plans never touch anything).

use glam::Vec2;

use crate::geometry;

/// Sides of the regular polygon that circumscribes every disc.
///
/// A taut path wraps the obstacles along arcs; wrapping the circumscribed `k`-gon instead costs
/// at most the factor `(k / pi) tan(pi / k)` on the wrapped part, 1.0032 for `k = 32`, so the
/// path-length error is below 0.33% (the straight legs between obstacles are exact).
pub const CIRCLE_SIDES: usize = 32;

/// The relative perimeter excess of the circumscribed polygon: `(k / pi) tan(pi / k) - 1`.
pub fn circumscribed_excess(sides: usize) -> f32 {
    let k = sides as f64;
    ((k / std::f64::consts::PI) * (std::f64::consts::PI / k).tan() - 1.0) as f32
}

/// A convex polygon, counter-clockwise, with its bounding circle for quick rejection.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexShape {
    /// Counter-clockwise vertices.
    pub vertices: Vec<Vec2>,
    /// Centre of the bounding circle.
    pub center: Vec2,
    /// Radius of the bounding circle.
    pub radius: f32,
}

impl ConvexShape {
    fn from_vertices(vertices: Vec<Vec2>) -> Self {
        let n = vertices.len().max(1) as f32;
        let center = vertices.iter().copied().sum::<Vec2>() / n;
        let radius = vertices
            .iter()
            .map(|v| v.distance(center))
            .fold(0.0, f32::max);
        Self {
            vertices,
            center,
            radius,
        }
    }

    /// The regular polygon of [`CIRCLE_SIDES`] sides circumscribing the disc `(center, radius)`.
    pub fn circumscribing(center: Vec2, radius: f32) -> Self {
        Self::circumscribing_with(center, radius, CIRCLE_SIDES)
    }

    /// The regular polygon of `sides` sides (at least 3) circumscribing the disc.
    pub fn circumscribing_with(center: Vec2, radius: f32, sides: usize) -> Self {
        Circumscriber::new(sides).around(center, radius)
    }

    /// The rectangle of points within `half_width` of segment `a b` whose projection falls on it.
    pub fn edge_band(a: Vec2, b: Vec2, half_width: f32) -> Option<Self> {
        let along = b - a;
        let length = along.length();
        if length <= f32::EPSILON {
            return None;
        }
        let normal = along.perp() / length * half_width;
        Some(Self::from_vertices(vec![
            a - normal,
            b - normal,
            b + normal,
            a + normal,
        ]))
    }

    /// Whether `point` is inside by more than `margin` (negative margin: a looser test).
    pub fn contains(&self, point: Vec2, margin: f32) -> bool {
        if point.distance_squared(self.center) > (self.radius + margin.abs()).powi(2) {
            return false;
        }
        let n = self.vertices.len();
        (0..n).all(|i| {
            let a = self.vertices[i];
            let b = self.vertices[(i + 1) % n];
            let edge = b - a;
            edge.perp_dot(point - a) > margin * edge.length()
        })
    }

    /// Whether the segment `p q` keeps more than `margin` (>= 0) away from the polygon: it
    /// neither enters it nor comes within `margin` of an edge.
    pub fn clear_of_segment(&self, p: Vec2, q: Vec2, margin: f32) -> bool {
        // The bounding circle passes through the vertices, so clearing it by `margin` clears
        // the polygon by `margin`.
        if geometry::distance_to_segment(self.center, p, q) > self.radius + margin {
            return true;
        }
        let n = self.vertices.len();
        !self.contains(p, 0.0)
            && (0..n).all(|i| {
                let (a, b) = (self.vertices[i], self.vertices[(i + 1) % n]);
                geometry::segment_segment_distance(p, q, a, b) > margin
            })
    }

    /// Whether the segment `p q` passes through the interior shrunk by `margin`: grazing an
    /// edge or touching a vertex does not block.
    pub fn blocks(&self, p: Vec2, q: Vec2, margin: f32) -> bool {
        let d = q - p;
        // Quick rejection: the segment stays outside the bounding circle.
        let length_squared = d.length_squared();
        let t = if length_squared > 0.0 {
            ((self.center - p).dot(d) / length_squared).clamp(0.0, 1.0)
        } else {
            0.0
        };
        if (p + d * t).distance_squared(self.center) >= self.radius * self.radius {
            return false;
        }
        // Cyrus-Beck clipping against the shrunk half-planes.
        let (mut enter, mut leave) = (0.0f32, 1.0f32);
        let n = self.vertices.len();
        for i in 0..n {
            let a = self.vertices[i];
            let b = self.vertices[(i + 1) % n];
            let edge = b - a;
            let edge_length = edge.length();
            // Signed inside-distance times the edge length: positive inside.
            let start = edge.perp_dot(p - a) - margin * edge_length;
            let rate = edge.perp_dot(d);
            if rate.abs() <= f32::EPSILON * edge_length * d.length().max(1.0) {
                if start <= 0.0 {
                    return false;
                }
            } else {
                let t = -start / rate;
                if rate > 0.0 {
                    enter = enter.max(t);
                } else {
                    leave = leave.min(t);
                }
                if enter >= leave {
                    return false;
                }
            }
        }
        (leave - enter) * d.length() > margin
    }
}

/// The regular `k`-gon's corner directions, computed once for many discs (a planner
/// circumscribes every obstacle at every step, and the sines and cosines are the cost). The
/// same arithmetic as one disc at a time, so the same bits.
#[derive(Debug, Clone, PartialEq)]
pub struct Circumscriber {
    /// Unit vectors from the centre to the corners, counter-clockwise.
    directions: Vec<Vec2>,
    /// `cos(pi / k)`, the apothem of the unit-circumradius polygon: a corner is at
    /// `radius / apothem`.
    apothem: f32,
}

impl Circumscriber {
    /// The table for polygons of `sides` sides (at least 3).
    pub fn new(sides: usize) -> Self {
        let k = sides.max(3);
        let step = std::f32::consts::TAU / k as f32;
        // Rotate by half a step so that the polygon's edges (not corners) face the axes. The
        // angles are hidden from the optimiser: folded at compile time, a sine can come out an
        // ulp away from the run-time one, and the polygon would depend on the call site.
        let directions = (0..k)
            .map(|i| {
                let angle = std::hint::black_box((i as f32 + 0.5) * step);
                Vec2::new(angle.cos(), angle.sin())
            })
            .collect();
        Self {
            directions,
            apothem: std::hint::black_box(step * 0.5).cos(),
        }
    }

    /// The polygon circumscribing the disc `(center, radius)`.
    pub fn around(&self, center: Vec2, radius: f32) -> ConvexShape {
        let corner = radius / self.apothem;
        ConvexShape::from_vertices(
            self.directions
                .iter()
                .map(|&direction| center + corner * direction)
                .collect(),
        )
    }

    /// [`Circumscriber::around`] into `shape`, its vertex list reused.
    pub fn around_into(&self, center: Vec2, radius: f32, shape: &mut ConvexShape) {
        let corner = radius / self.apothem;
        let mut vertices = std::mem::take(&mut shape.vertices);
        vertices.clear();
        vertices.extend(
            self.directions
                .iter()
                .map(|&direction| center + corner * direction),
        );
        *shape = ConvexShape::from_vertices(vertices);
    }
}

/// The boundary made counter-clockwise (the world contract says it is, but a reversed polygon
/// costs nothing to accept).
pub fn counter_clockwise(boundary: &[Vec2]) -> Vec<Vec2> {
    let n = boundary.len();
    let twice_area: f32 = (0..n)
        .map(|i| boundary[i].perp_dot(boundary[(i + 1) % n]))
        .sum();
    let mut out = boundary.to_vec();
    if twice_area < 0.0 {
        out.reverse();
    }
    out
}

/// The configuration-space obstacles of the walls for an agent of `agent_radius`: one band per
/// edge and one circumscribed disc per vertex.
pub fn wall_shapes(boundary: &[Vec2], agent_radius: f32) -> Vec<ConvexShape> {
    wall_shapes_with(boundary, agent_radius, CIRCLE_SIDES)
}

/// [`wall_shapes`] with corner discs of `sides` sides.
pub fn wall_shapes_with(boundary: &[Vec2], agent_radius: f32, sides: usize) -> Vec<ConvexShape> {
    wall_shapes_cutting(boundary, agent_radius, sides).0
}

/// [`wall_shapes_with`], and for each shape whether it cuts into the free space: a corner disc
/// the two edges' bands already cover inside the boundary ([`corner_covered`]) does not, so the
/// boundary minus the others is the same free space.
pub fn wall_shapes_cutting(
    boundary: &[Vec2],
    agent_radius: f32,
    sides: usize,
) -> (Vec<ConvexShape>, Vec<bool>) {
    let n = boundary.len();
    let corners = Circumscriber::new(sides);
    let mut shapes = Vec::with_capacity(2 * n);
    let mut cutting = Vec::with_capacity(2 * n);
    for i in 0..n {
        let a = boundary[i];
        let b = boundary[(i + 1) % n];
        if let Some(band) = ConvexShape::edge_band(a, b, agent_radius) {
            shapes.push(band);
            cutting.push(true);
        }
        shapes.push(corners.around(a, agent_radius));
        cutting.push(!corner_covered(boundary, i, agent_radius, sides));
    }
    (shapes, cutting)
}

/// Whether the circumscribed `sides`-gon of radius `agent_radius` around the counter-clockwise
/// `boundary`'s vertex `i` is inside the two edges' bands wherever it is inside the boundary.
///
/// At a convex corner of interior angle `theta`, a point inside the boundary and within the
/// polygon (at most `r = agent_radius / cos(pi / sides)` from the vertex) makes an angle of at
/// most `theta / 2` with one of the two edges, so it is at most `r sin(theta / 2)` from that
/// edge's line and projects onto the edge if the edge is longer than `r`: inside the band of
/// half-width `agent_radius` when `sin(theta / 2) < cos(pi / sides)`. A hundredth of the radius
/// is kept in hand (millimetres, against the free space's grid of micrometres), so the
/// polygon's edges stay off the bands' edges and the free space's rings do not change.
pub fn corner_covered(boundary: &[Vec2], i: usize, agent_radius: f32, sides: usize) -> bool {
    let n = boundary.len();
    if n < 3 {
        return false;
    }
    let vertex = boundary[i % n];
    let (to_previous, to_next) = (
        boundary[(i + n - 1) % n] - vertex,
        boundary[(i + 1) % n] - vertex,
    );
    let reach = agent_radius / (std::f32::consts::PI / sides.max(3) as f32).cos();
    let (previous_length, next_length) = (to_previous.length(), to_next.length());
    if to_next.perp_dot(to_previous) <= 0.0 || previous_length.min(next_length) <= 1.01 * reach {
        // Reflex or flat (the disc fills the gap between the bands), or an edge too short.
        return false;
    }
    let cos_theta = to_previous.dot(to_next) / (previous_length * next_length);
    let sin_half = ((1.0 - cos_theta) / 2.0).max(0.0).sqrt();
    sin_half * reach <= 0.99 * agent_radius
}

/// Whether `point` is strictly inside the polygon (even-odd rule).
pub fn polygon_contains(polygon: &[Vec2], point: Vec2) -> bool {
    let n = polygon.len();
    let mut inside = false;
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let (a, b) = (polygon[i], polygon[j]);
        if (a.y > point.y) != (b.y > point.y) {
            let x = a.x + (point.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if point.x < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circumscribed_polygon_contains_its_disc_and_is_tight() {
        let shape = ConvexShape::circumscribing(Vec2::new(1.0, 2.0), 0.5);
        for i in 0..360 {
            let angle = (i as f32).to_radians();
            let on_circle = Vec2::new(1.0, 2.0) + 0.499 * Vec2::new(angle.cos(), angle.sin());
            assert!(shape.contains(on_circle, 0.0), "{on_circle}");
            let outside = Vec2::new(1.0, 2.0) + 0.505 * Vec2::new(angle.cos(), angle.sin());
            assert!(!shape.contains(outside, 0.0), "{outside}");
        }
    }

    #[test]
    fn one_table_circumscribes_as_each_disc_alone() {
        // The polygon as computed before the table, one disc at a time (at run time).
        let alone = |center: Vec2, radius: f32, k: usize| {
            let step = std::f32::consts::TAU / k as f32;
            let corner = radius / std::hint::black_box(step * 0.5).cos();
            (0..k)
                .map(|i| {
                    let angle = std::hint::black_box((i as f32 + 0.5) * step);
                    center + corner * Vec2::new(angle.cos(), angle.sin())
                })
                .collect::<Vec<_>>()
        };
        for k in [3, 12, 32] {
            let table = Circumscriber::new(k);
            for i in 0..50 {
                let center = Vec2::new(0.37 * i as f32 - 7.0, 13.1 - 0.29 * i as f32);
                let radius = 0.05 + 0.11 * i as f32;
                let shape = table.around(center, radius);
                assert_eq!(
                    shape.vertices,
                    alone(center, radius, k),
                    "{k} sides, disc {i}"
                );
                assert_eq!(shape, ConvexShape::circumscribing_with(center, radius, k));
            }
        }
    }

    #[test]
    fn excess_bound_is_below_half_a_percent() {
        assert!(circumscribed_excess(CIRCLE_SIDES) < 0.005);
        assert!(circumscribed_excess(CIRCLE_SIDES) > 0.003);
        assert!(circumscribed_excess(16) > 0.01);
    }

    #[test]
    fn segment_through_square_blocks_grazing_does_not() {
        let square = ConvexShape::edge_band(Vec2::new(0.0, 0.0), Vec2::new(2.0, 0.0), 1.0).unwrap();
        assert!(square.blocks(Vec2::new(-1.0, 0.0), Vec2::new(3.0, 0.0), 1e-4));
        // Along the top edge.
        assert!(!square.blocks(Vec2::new(-1.0, 1.0), Vec2::new(3.0, 1.0), 1e-4));
        // Ending at a corner, from outside.
        assert!(!square.blocks(Vec2::new(-1.0, 2.0), Vec2::new(0.0, 1.0), 1e-4));
        // Missing entirely.
        assert!(!square.blocks(Vec2::new(-1.0, 3.0), Vec2::new(3.0, 3.0), 1e-4));
        // Starting inside.
        assert!(square.blocks(Vec2::new(1.0, 0.0), Vec2::new(5.0, 5.0), 1e-4));
    }

    #[test]
    fn a_segment_clears_a_shape_only_beyond_the_margin() {
        let square = ConvexShape::edge_band(Vec2::new(0.0, 0.0), Vec2::new(2.0, 0.0), 1.0).unwrap();
        let clear = |p: Vec2, q: Vec2| square.clear_of_segment(p, q, 0.01);
        assert!(clear(Vec2::new(-1.0, 1.02), Vec2::new(3.0, 1.02)));
        assert!(
            !clear(Vec2::new(-1.0, 1.005), Vec2::new(3.0, 1.005)),
            "within the margin"
        );
        assert!(!clear(Vec2::new(-1.0, 0.0), Vec2::new(3.0, 0.0)), "through");
        assert!(!clear(Vec2::new(0.5, 0.0), Vec2::new(1.5, 0.5)), "inside");
        // Past a corner, off the bounding circle's quick test.
        assert!(clear(Vec2::new(-1.0, 2.0), Vec2::new(-0.5, 3.0)));
        assert!(
            !clear(Vec2::new(-1.0, 1.0), Vec2::new(0.0, 1.0)),
            "touching the corner"
        );
    }

    #[test]
    fn clockwise_boundary_is_reversed() {
        let cw = [
            Vec2::ZERO,
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 0.0),
        ];
        let ccw = counter_clockwise(&cw);
        assert_eq!(ccw[0], Vec2::new(1.0, 0.0));
        assert!(polygon_contains(&ccw, Vec2::new(0.5, 0.5)));
        assert!(!polygon_contains(&ccw, Vec2::new(1.5, 0.5)));
    }
}
