//! The navmesh of the free space, built so that the triangulation never sees a crossing,
//! overlapping or near-degenerate constraint.
//!
//! The configuration-space shapes overlap each other and the boundary. Handing them to a
//! constrained Delaunay triangulation as they are makes it intersect crossing constraints in
//! floating point, which loops or panics on near-degenerate crossings (spade under polyanya
//! did, on about 1% of worlds). Here instead:
//! 1. every vertex is snapped to a power-of-two grid fine enough to be invisible in `L*` (about
//!    1/4,000,000 of the world's extent) and exactly representable in `f32`;
//! 2. the free space, boundary minus the union of the shapes, is computed on that integer grid
//!    by i_overlay, exactly: its rings do not cross, duplicate vertices and collinear points
//!    are gone and contours of negligible area (slivers) are dropped;
//! 3. spade triangulates those rings with every constraint inserted as a plain edge (a
//!    conflict would be an error, never a split), and the faces are classified topologically:
//!    i_overlay orients every ring with the free side on its left, so the face to the left of
//!    a constraint is free, and the flood fill across unconstrained edges needs no
//!    point-in-polygon test.

use glam::Vec2;
use i_overlay::core::fill_rule::FillRule;
use i_overlay::core::overlay::{IntOverlayOptions, Overlay, ShapeType};
use i_overlay::core::overlay_rule::OverlayRule;
use i_overlay::core::solver::Solver;
use i_overlay::i_float::int::point::IntPoint;
use i_overlay::i_shape::int::shape::{IntShape, IntShapes};
use polyanya::{Layer, Mesh, Polygon, Vertex};
use spade::handles::{FixedFaceHandle, FixedVertexHandle, InnerTag};
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

use super::PlanError;
use super::shapes::ConvexShape;

/// Grid resolution: the largest coordinate of the geometry maps to at most `2^GRID_BITS` grid
/// steps, leaving 8x headroom below `2^24` (where `f32` stops representing integers exactly)
/// for shapes added later that stick out of the boundary.
const GRID_BITS: i32 = 21;

/// Contours smaller than this many square grid steps are slivers and dropped.
const SLIVER_AREA: u64 = 64;

/// Integer coordinates of at most this magnitude convert to `f32` exactly.
const GRID_LIMIT: f32 = (1 << 24) as f32;

/// The snapping grid: a power-of-two step, so grid points are exact in `f32` and `f64`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Grid {
    step: f32,
}

impl Grid {
    /// The grid for geometry whose coordinates are at most `extent` in magnitude.
    fn for_extent(extent: f32) -> Self {
        let exponent = extent.max(f32::MIN_POSITIVE).log2().ceil() as i32;
        Self {
            step: 2f32.powi((exponent - GRID_BITS).clamp(-120, 120)),
        }
    }

    fn snap(&self, p: Vec2) -> IntPoint {
        let q = (p / self.step)
            .round()
            .clamp(Vec2::splat(-GRID_LIMIT), Vec2::splat(GRID_LIMIT));
        IntPoint::new(q.x as i32, q.y as i32)
    }

    fn point(&self, q: IntPoint) -> Vec2 {
        Vec2::new(q.x as f32, q.y as f32) * self.step
    }
}

/// The free space of the agent's centre: the boundary minus the union of forbidden shapes, as
/// exact integer rings (outer rings counter-clockwise, holes clockwise).
#[derive(Debug, Clone)]
pub(crate) struct FreeSpace {
    grid: Grid,
    shapes: IntShapes,
}

fn overlay_options() -> IntOverlayOptions {
    IntOverlayOptions {
        min_output_area: SLIVER_AREA,
        ogc: true,
        ..IntOverlayOptions::default()
    }
}

impl FreeSpace {
    /// `boundary` (a simple polygon, either orientation) minus every shape of `forbidden`.
    pub(crate) fn new(boundary: &[Vec2], forbidden: &[ConvexShape]) -> Self {
        let extent = boundary
            .iter()
            .chain(forbidden.iter().flat_map(|s| &s.vertices))
            .map(|p| p.abs().max_element())
            .fold(0.0, f32::max);
        let grid = Grid::for_extent(extent);
        let outer: Vec<IntPoint> = boundary.iter().map(|&p| grid.snap(p)).collect();
        let shapes = Self::subtract(grid, &[vec![outer]], forbidden);
        Self { grid, shapes }
    }

    /// This free space minus more shapes (on the same grid).
    pub(crate) fn without(&self, forbidden: &[ConvexShape]) -> Self {
        Self {
            grid: self.grid,
            shapes: Self::subtract(self.grid, &self.shapes, forbidden),
        }
    }

    fn subtract(grid: Grid, subject: &[IntShape], forbidden: &[ConvexShape]) -> IntShapes {
        let edges = subject.iter().flatten().map(Vec::len).sum::<usize>()
            + forbidden.iter().map(|s| s.vertices.len()).sum::<usize>();
        let mut overlay = Overlay::new_custom(edges, overlay_options(), Solver::default());
        overlay.add_shapes(subject, ShapeType::Subject);
        for shape in forbidden {
            overlay.add_path_iter(
                shape.vertices.iter().map(|&p| grid.snap(p)),
                ShapeType::Clip,
            );
        }
        // NonZero: overlapping clip shapes count as their union.
        overlay.overlay(OverlayRule::Difference, FillRule::NonZero)
    }

    /// The baked navmesh of the free space; `Ok(None)` if the free space is empty.
    ///
    /// The error means the triangulation met a constraint conflict that clean input cannot
    /// have: it is reported (the property sweep in `bench/geometry_sweep.sh` counts them, and
    /// found none), never papered over.
    pub(crate) fn mesh(&self) -> Result<Option<Mesh>, PlanError> {
        let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::new();
        // All vertices first: a later insertion could split an existing constraint edge.
        let mut rings: Vec<Vec<FixedVertexHandle>> = Vec::new();
        for ring in self.shapes.iter().flatten() {
            let mut handles = Vec::with_capacity(ring.len());
            for &q in ring {
                let p = self.grid.point(q);
                let handle = cdt
                    .insert(Point2::new(f64::from(p.x), f64::from(p.y)))
                    .map_err(|_| PlanError::Triangulation)?;
                handles.push(handle);
            }
            rings.push(handles);
        }
        // Every directed constraint edge, free space on its left.
        let mut free_left = Vec::new();
        for ring in &rings {
            for (i, &from) in ring.iter().enumerate() {
                let to = ring[(i + 1) % ring.len()];
                if from == to {
                    continue;
                }
                let added = cdt.try_add_constraint(from, to);
                if added.is_empty() {
                    return Err(PlanError::Triangulation);
                }
                free_left.extend(added.into_iter().map(|e| {
                    let edge = cdt.directed_edge(e);
                    (edge.from().fix(), edge.to().fix())
                }));
            }
        }
        let free = classify(&cdt, &free_left)?;
        Ok(build_mesh(&cdt, &free))
    }
}

/// Whether each face (by index) is free: seeded from the constraint edges, flooded across
/// unconstrained edges. A face labelled both ways means the rings were not clean.
fn classify(
    cdt: &ConstrainedDelaunayTriangulation<Point2<f64>>,
    free_left: &[(FixedVertexHandle, FixedVertexHandle)],
) -> Result<Vec<bool>, PlanError> {
    let mut label: Vec<Option<bool>> = vec![None; cdt.num_all_faces()];
    let mut stack = Vec::new();
    let mut set = |face: FixedFaceHandle<InnerTag>, free: bool, stack: &mut Vec<_>| match label
        [face.index()]
    {
        Some(known) if known != free => Err(PlanError::Triangulation),
        Some(_) => Ok(()),
        None => {
            label[face.index()] = Some(free);
            stack.push((face, free));
            Ok(())
        }
    };
    for &(from, to) in free_left {
        let edge = cdt
            .get_edge_from_neighbors(from, to)
            .ok_or(PlanError::Triangulation)?;
        for (face, free) in [(edge.face(), true), (edge.rev().face(), false)] {
            if let Some(inner) = face.as_inner() {
                set(inner.fix(), free, &mut stack)?;
            } else if free {
                // The free side of a ring is never outside the convex hull.
                return Err(PlanError::Triangulation);
            }
        }
    }
    while let Some((face, free)) = stack.pop() {
        for edge in cdt.face(face).adjacent_edges() {
            if edge.is_constraint_edge() {
                continue;
            }
            if let Some(neighbour) = edge.rev().face().as_inner() {
                set(neighbour.fix(), free, &mut stack)?;
            }
        }
    }
    Ok(label.into_iter().map(|l| l == Some(true)).collect())
}

/// The navmesh of the free faces (the layout of polyanya's own `Triangulation::as_layer`:
/// triangles counter-clockwise, each vertex listing its polygons around it, `u32::MAX` for
/// the outside), merged into convex polygons and baked.
fn build_mesh(cdt: &ConstrainedDelaunayTriangulation<Point2<f64>>, free: &[bool]) -> Option<Mesh> {
    let mut face_to_polygon = vec![u32::MAX; cdt.num_all_faces()];
    let mut polygons = Vec::new();
    for face in cdt.inner_faces() {
        if free[face.fix().index()] {
            face_to_polygon[face.fix().index()] = polygons.len() as u32;
            polygons.push(Polygon::new(
                face.vertices()
                    .iter()
                    .map(|v| v.fix().index() as u32)
                    .collect(),
                false,
            ));
        }
    }
    if polygons.is_empty() {
        return None;
    }
    let vertices = cdt
        .vertices()
        .map(|vertex| {
            let mut around: Vec<u32> = vertex
                .out_edges()
                .map(|edge| face_to_polygon[edge.face().fix().index()])
                .collect();
            match around.iter().position(|&p| p != u32::MAX) {
                None => around = vec![u32::MAX],
                Some(first) => {
                    around.rotate_left(first);
                    around.dedup();
                }
            }
            let p = vertex.position();
            Vertex::new(Vec2::new(p.x as f32, p.y as f32), around)
        })
        .collect();
    let mut layer = Layer::default();
    layer.vertices = vertices;
    layer.polygons = polygons;
    let mut mesh = Mesh {
        layers: vec![layer],
        ..Mesh::default()
    };
    mesh.merge_polygons();
    mesh.bake();
    Some(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(size: f32) -> Vec<Vec2> {
        vec![
            Vec2::ZERO,
            Vec2::new(size, 0.0),
            Vec2::new(size, size),
            Vec2::new(0.0, size),
        ]
    }

    #[test]
    fn grid_points_are_exact_and_fine() {
        let grid = Grid::for_extent(50.0);
        assert_eq!(grid.step, 2f32.powi(6 - GRID_BITS));
        let p = Vec2::new(12.345_678, -49.99);
        let back = grid.point(grid.snap(p));
        assert!(back.distance(p) <= grid.step, "{back} vs {p}");
        assert_eq!(grid.point(grid.snap(back)), back);
    }

    #[test]
    fn overlapping_shapes_merge_into_one_hole() {
        let shapes = [
            ConvexShape::circumscribing(Vec2::new(4.0, 5.0), 1.0),
            ConvexShape::circumscribing(Vec2::new(5.0, 5.0), 1.0),
        ];
        let free = FreeSpace::new(&square(10.0), &shapes);
        assert_eq!(free.shapes.len(), 1);
        assert_eq!(
            free.shapes[0].len(),
            2,
            "one outer ring and one merged hole"
        );
        let mesh = free.mesh().unwrap().unwrap();
        assert!(mesh.point_in_mesh(Vec2::new(1.0, 1.0)));
        assert!(!mesh.point_in_mesh(Vec2::new(4.5, 5.0)));
        assert!(!mesh.point_in_mesh(Vec2::new(11.0, 5.0)));
    }

    #[test]
    fn a_shape_cutting_the_room_in_two_gives_two_components() {
        let wall = ConvexShape::edge_band(Vec2::new(5.0, -1.0), Vec2::new(5.0, 11.0), 0.5).unwrap();
        let free = FreeSpace::new(&square(10.0), &[wall]);
        assert_eq!(free.shapes.len(), 2);
        let mesh = free.mesh().unwrap().unwrap();
        assert!(mesh.point_in_mesh(Vec2::new(2.0, 5.0)));
        assert!(mesh.point_in_mesh(Vec2::new(8.0, 5.0)));
        assert!(
            mesh.path(Vec2::new(2.0, 5.0), Vec2::new(8.0, 5.0))
                .is_none()
        );
    }

    #[test]
    fn everything_forbidden_is_no_mesh() {
        let cover = ConvexShape::circumscribing(Vec2::new(5.0, 5.0), 20.0);
        let free = FreeSpace::new(&square(10.0), &[cover]);
        assert!(free.mesh().unwrap().is_none());
    }

    #[test]
    fn shapes_touching_at_a_vertex_and_sharing_an_edge_triangulate() {
        // Degenerate on purpose: two squares sharing an edge, a third touching a corner, one
        // duplicated and one of zero area.
        let unit =
            |x: f32, y: f32| ConvexShape::edge_band(Vec2::new(x, y), Vec2::new(x + 1.0, y), 0.5);
        let shapes: Vec<_> = [
            unit(2.0, 2.0),
            unit(3.0, 2.0),
            unit(4.0, 3.0),
            unit(4.0, 3.0),
        ]
        .into_iter()
        .flatten()
        .chain([ConvexShape::circumscribing(Vec2::new(7.0, 7.0), 0.0)])
        .collect();
        let free = FreeSpace::new(&square(10.0), &shapes);
        let mesh = free.mesh().unwrap().unwrap();
        let path = mesh.path(Vec2::new(1.0, 2.0), Vec2::new(6.0, 2.0)).unwrap();
        assert!(path.length > 5.0, "{}", path.length);
    }
}
