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
//!
//! The mesh is then queried through [`Navmesh`], which skips polyanya's polygon finder (see
//! there) without changing any answer.

use glam::{DVec2, Vec2};
use i_overlay::core::fill_rule::FillRule;
use i_overlay::core::overlay::{IntOverlayOptions, Overlay, ShapeType};
use i_overlay::core::overlay_rule::OverlayRule;
use i_overlay::core::solver::Solver;
use i_overlay::i_float::int::point::IntPoint;
use i_overlay::i_shape::int::shape::{IntShape, IntShapes};
use polyanya::{Coords, Layer, Mesh, Polygon, Vertex};
use spade::handles::{FixedDirectedEdgeHandle, FixedFaceHandle, FixedVertexHandle, InnerTag};
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

use super::PlanError;
use super::shapes::ConvexShape;

/// Grid resolution: the largest coordinate of the geometry maps to at most `2^GRID_BITS` grid
/// steps, leaving 8x headroom below `2^24` (where `f32` stops representing integers exactly)
/// for shapes added later that stick out of the boundary.
const GRID_BITS: i32 = 21;

/// How far (metres) inside a part of the free space a point must be for
/// [`FreeSpace::separates`] to place it: far above `f64` rounding in grid units, and above the
/// reach of polyanya's point location past a polygon's edge (its 1e-4 tolerance on cross
/// products puts a point within about a centimetre of an edge on it).
const SURELY_INSIDE: f32 = 0.02;

/// Polyanya's defaults for placing a point on the mesh (`Mesh::search_delta`, `search_steps`):
/// [`FreeSpace::surely_no_path`] reads the ends as the search will.
const SEARCH_DELTA: f32 = 0.1;
const SEARCH_STEPS: u32 = 2;

/// Where a point is in the free space, told only beyond [`SURELY_INSIDE`] from every ring.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Place {
    /// Inside this shape (by index).
    In(usize),
    /// Outside every shape.
    Out,
    /// Too close to a ring to say.
    Unsure,
}

/// A ring's bounding box, in grid units.
#[derive(Debug, Clone, Copy)]
struct RingBox {
    min: DVec2,
    max: DVec2,
}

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
        Self::cut(boundary, forbidden, |_| true)
    }

    /// [`FreeSpace::new`] with only the shapes `cutting` (by index) subtracted: for shapes that
    /// leave the free space as it is (a covered wall corner, `shapes::corner_covered`). The
    /// grid is still that of every shape, so the rings are the same points.
    pub(crate) fn cut(
        boundary: &[Vec2],
        forbidden: &[ConvexShape],
        cutting: impl Fn(usize) -> bool,
    ) -> Self {
        let extent = boundary
            .iter()
            .chain(forbidden.iter().flat_map(|s| &s.vertices))
            .map(|p| p.abs().max_element())
            .fold(0.0, f32::max);
        let grid = Grid::for_extent(extent);
        let outer: Vec<IntPoint> = boundary.iter().map(|&p| grid.snap(p)).collect();
        let kept = forbidden
            .iter()
            .enumerate()
            .filter(|&(k, _)| cutting(k))
            .map(|(_, s)| s);
        let shapes = Self::subtract(grid, &[vec![outer]], kept);
        Self { grid, shapes }
    }

    /// This free space minus more shapes (on the same grid).
    #[cfg(test)]
    pub(crate) fn without(&self, forbidden: &[ConvexShape]) -> Self {
        self.without_in(forbidden, &mut MeshBuffers::default())
    }

    /// [`FreeSpace::without`], with the subtraction's buffers taken from `buffers`.
    pub(crate) fn without_in(&self, forbidden: &[ConvexShape], buffers: &mut MeshBuffers) -> Self {
        let overlay = buffers
            .overlay
            .get_or_insert_with(|| Overlay::new_custom(0, overlay_options(), Solver::default()));
        Self {
            grid: self.grid,
            shapes: Self::subtract_in(overlay, self.grid, &self.shapes, forbidden.iter()),
        }
    }

    fn subtract<'a>(
        grid: Grid,
        subject: &[IntShape],
        forbidden: impl Iterator<Item = &'a ConvexShape> + Clone,
    ) -> IntShapes {
        let edges = subject.iter().flatten().map(Vec::len).sum::<usize>()
            + forbidden.clone().map(|s| s.vertices.len()).sum::<usize>();
        let mut overlay = Overlay::new_custom(edges, overlay_options(), Solver::default());
        Self::subtract_in(&mut overlay, grid, subject, forbidden)
    }

    /// `subject` minus `forbidden` on `overlay` (emptied first: i_overlay keeps only its
    /// working buffers from one overlay to the next, so the result is that of a fresh one).
    fn subtract_in<'a>(
        overlay: &mut Overlay,
        grid: Grid,
        subject: &[IntShape],
        forbidden: impl Iterator<Item = &'a ConvexShape>,
    ) -> IntShapes {
        overlay.clear();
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

    /// Whether `a` and `b` are surely in different connected parts of the free space: each is
    /// inside one part, at least [`SURELY_INSIDE`] from its rings, and they are not the same.
    ///
    /// i_overlay's output is OGC-valid: each shape (an outer ring and its holes) is one
    /// connected region, and two shapes touch at most at points, so no navmesh polygon
    /// joins them. A draw whose start and goal are separated thus has no path, and it is known
    /// before the triangulation (rejected draws are about a fifth of `World::generate`'s plans).
    pub(crate) fn separates(&self, a: Vec2, b: Vec2) -> bool {
        let boxes = self.ring_boxes();
        matches!(
            (self.place(a, &boxes), self.place(b, &boxes)),
            (Place::In(i), Place::In(j)) if i != j
        )
    }

    /// Whether polyanya surely finds no path on this free space's mesh from `a` to `b` as it
    /// reads them (`Mesh::path`: each end is placed in the polygons at the first of its samples
    /// that is in any, the point itself, then a half circle at the search distance): an end
    /// whose every sample is surely outside the free space, or ends placed in different parts.
    ///
    /// A sample at least [`SURELY_INSIDE`] from every ring is surely in a polygon of the part
    /// it is in (or in none, outside every part), as for [`FreeSpace::separates`], which this
    /// extends to ends off the free space (`replan`'s agent in the slack of a circumscribed
    /// shape). A sample nearer a ring leaves the question open.
    pub(crate) fn surely_no_path(&self, a: Vec2, b: Vec2) -> bool {
        let boxes = self.ring_boxes();
        match (self.reading(a, &boxes), self.reading(b, &boxes)) {
            (Place::Out, _) | (_, Place::Out) => true,
            (Place::In(i), Place::In(j)) => i != j,
            _ => false,
        }
    }

    /// Where polyanya's search places `point`: the place of its first sample that is not
    /// surely outside, [`Place::Out`] if none is in the free space.
    fn reading(&self, point: Vec2, boxes: &[RingBox]) -> Place {
        for step in 0..SEARCH_STEPS {
            let sample = 10;
            for i in 0..=(sample * step) {
                let angle = i as f32 * std::f32::consts::TAU / (sample * (step + 1)) as f32;
                let (x, y) = angle.sin_cos();
                match self.place(point + Vec2::new(x, y) * SEARCH_DELTA * step as f32, boxes) {
                    Place::Out => continue,
                    place => return place,
                }
            }
        }
        Place::Out
    }

    /// Every ring's bounding box (grid units), ring by ring.
    fn ring_boxes(&self) -> Vec<RingBox> {
        self.shapes
            .iter()
            .flatten()
            .map(|ring| {
                ring.iter().fold(
                    RingBox {
                        min: DVec2::INFINITY,
                        max: DVec2::NEG_INFINITY,
                    },
                    |b, q| {
                        let q = DVec2::new(f64::from(q.x), f64::from(q.y));
                        RingBox {
                            min: b.min.min(q),
                            max: b.max.max(q),
                        }
                    },
                )
            })
            .collect()
    }

    /// The shape `point` is inside, or outside every shape, by at least [`SURELY_INSIDE`] from
    /// every ring; `boxes` are [`FreeSpace::ring_boxes`].
    ///
    /// A ring whose box, grown by twice the margin, does not hold the point is passed over: no
    /// edge of it is within the margin, and it adds an even number of crossings (none for a
    /// point above, below or right of the box; left of it, the ray toward `+x` crosses every
    /// edge that straddles the point's height, and a closed ring has an even number of those).
    fn place(&self, point: Vec2, boxes: &[RingBox]) -> Place {
        // In grid units, where the ring vertices are integers.
        let p = point.as_dvec2() / f64::from(self.grid.step);
        let margin = f64::from(SURELY_INSIDE / self.grid.step);
        let mut place = Place::Out;
        let mut boxes = boxes.iter();
        for (index, shape) in self.shapes.iter().enumerate() {
            // Crossing parity over the outer ring and the holes.
            let mut inside = false;
            for ring in shape {
                let RingBox { min, max } = boxes.next().copied().unwrap_or(RingBox {
                    min: DVec2::NEG_INFINITY,
                    max: DVec2::INFINITY,
                });
                if p.cmplt(min - 2.0 * margin).any() || p.cmpgt(max + 2.0 * margin).any() {
                    continue;
                }
                for (i, &q0) in ring.iter().enumerate() {
                    let q1 = ring[(i + 1) % ring.len()];
                    let (a, b) = (
                        DVec2::new(f64::from(q0.x), f64::from(q0.y)),
                        DVec2::new(f64::from(q1.x), f64::from(q1.y)),
                    );
                    if segment_distance(p, a, b) < margin {
                        return Place::Unsure;
                    }
                    if (a.y > p.y) != (b.y > p.y)
                        && p.x < a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y)
                    {
                        inside = !inside;
                    }
                }
            }
            if inside {
                place = Place::In(index);
            }
        }
        place
    }

    /// The navmesh of the free space; `Ok(None)` if the free space is empty.
    ///
    /// The error means the triangulation met a constraint conflict that clean input cannot
    /// have: it is reported (the property sweep in `bench/geometry_sweep.sh` counts them, and
    /// found none), never papered over.
    ///
    /// Polyanya's islands are not computed: they only let a search between two islands give up
    /// at once, and the start and goal that [`FreeSpace::separates`] does not decide (within
    /// [`SURELY_INSIDE`] of a ring) are too few to pay for the flood over every mesh. The
    /// search finds no path between islands either way.
    pub(crate) fn mesh(&self) -> Result<Option<Navmesh>, PlanError> {
        self.mesh_with(&mut MeshBuffers::default())
    }

    /// [`FreeSpace::mesh`], its working arrays and its polygons' and vertices' lists taken
    /// from `spare` while it has any (see [`Navmesh::recycle`]).
    pub(crate) fn mesh_with(&self, spare: &mut MeshBuffers) -> Result<Option<Navmesh>, PlanError> {
        let Some(mut layer) = self.triangles(spare)? else {
            return Ok(None);
        };
        merge_polygons(&mut layer, spare);
        Ok(Some(Navmesh::new(Mesh {
            layers: vec![layer],
            ..Mesh::default()
        })))
    }

    /// The constrained Delaunay triangulation of the free space, its free triangles as
    /// polyanya's layer; `Ok(None)` if the free space is empty.
    fn triangles(&self, spare: &mut MeshBuffers) -> Result<Option<Layer>, PlanError> {
        self.triangles_in(spare, true)
    }

    /// [`FreeSpace::triangles`]; `take_present` false adds every constraint through spade
    /// (to test the shortcut below against).
    fn triangles_in(
        &self,
        spare: &mut MeshBuffers,
        take_present: bool,
    ) -> Result<Option<Layer>, PlanError> {
        // Room for everything up front (Euler: about 3 edges and 2 faces per vertex): growing
        // the arrays was a tenth of the triangulation. Capacity changes no handle.
        let vertices = self.shapes.iter().flatten().map(Vec::len).sum::<usize>();
        let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::with_capacity(
            vertices,
            3 * vertices,
            2 * vertices,
        );
        // All vertices first: a later insertion could split an existing constraint edge.
        let handles = &mut spare.handles;
        handles.clear();
        for &q in self.shapes.iter().flatten().flatten() {
            let p = self.grid.point(q);
            let handle = cdt
                .insert(Point2::new(f64::from(p.x), f64::from(p.y)))
                .map_err(|_| PlanError::Triangulation)?;
            handles.push(handle);
        }
        // Every directed constraint edge, free space on its left. Constraint edges are never
        // flipped and no vertex is added, so their handles hold to the end.
        //
        // When every ring edge is already an edge of the triangulation (most meshes), spade's
        // `try_add_constraint` would only flag each (its line walk meets the one edge from
        // `from` to `to`: no flip, that edge returned), and the flags serve only the flood
        // below: so the edges are taken as they are, flagged here. Otherwise the constraints
        // are added, in the same order as ever, from the first.
        let free_left = &mut spare.free_left;
        free_left.clear();
        let present = take_present
            && ring_edges(&self.shapes, handles).all(|(from, to)| {
                match cdt.get_edge_from_neighbors(from, to) {
                    Some(edge) => {
                        free_left.push(edge.fix());
                        true
                    }
                    None => false,
                }
            });
        #[cfg(test)]
        {
            spare.took_present = present;
        }
        if !present {
            free_left.clear();
            for (from, to) in ring_edges(&self.shapes, handles) {
                let added = cdt.try_add_constraint(from, to);
                if added.is_empty() {
                    return Err(PlanError::Triangulation);
                }
                free_left.extend(added);
            }
        }
        let constraint = &mut spare.constraint;
        constraint.clear();
        constraint.resize(cdt.num_undirected_edges(), false);
        for edge in free_left.iter() {
            constraint[edge.as_undirected().index()] = true;
        }
        classify(
            &cdt,
            free_left,
            constraint,
            &mut spare.labels,
            &mut spare.stack,
        )?;
        Ok(triangle_layer(&cdt, spare))
    }
}

/// The rings' edges as vertex handles, ring by ring, `handles` holding the rings' vertices in
/// order; an edge between two points that snapped to one vertex is skipped.
fn ring_edges<'a>(
    shapes: &'a IntShapes,
    handles: &'a [FixedVertexHandle],
) -> impl Iterator<Item = (FixedVertexHandle, FixedVertexHandle)> + 'a {
    let mut rest = handles;
    shapes.iter().flatten().flat_map(move |ring| {
        let (ring, after) = rest.split_at(ring.len());
        rest = after;
        let next = ring.iter().skip(1).chain(ring.first());
        ring.iter()
            .zip(next)
            .map(|(&from, &to)| (from, to))
            .filter(|(from, to)| from != to)
    })
}

/// The distance from `p` to the segment `a b`.
fn segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let t = if ab == DVec2::ZERO {
        0.0
    } else {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    };
    p.distance(a + t * ab)
}

/// Whether each face (by index) is free (`Some(true)` in `label`): seeded from the constraint
/// edges, flooded across the edges that are not (`constraint`, by undirected edge index). A
/// face labelled both ways means the rings were not clean.
fn classify(
    cdt: &ConstrainedDelaunayTriangulation<Point2<f64>>,
    free_left: &[FixedDirectedEdgeHandle],
    constraint: &[bool],
    label: &mut Vec<Option<bool>>,
    stack: &mut Vec<(FixedFaceHandle<InnerTag>, bool)>,
) -> Result<(), PlanError> {
    label.clear();
    label.resize(cdt.num_all_faces(), None);
    stack.clear();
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
    for &edge in free_left {
        let edge = cdt.directed_edge(edge);
        for (face, free) in [(edge.face(), true), (edge.rev().face(), false)] {
            if let Some(inner) = face.as_inner() {
                set(inner.fix(), free, stack)?;
            } else if free {
                // The free side of a ring is never outside the convex hull.
                return Err(PlanError::Triangulation);
            }
        }
    }
    while let Some((face, free)) = stack.pop() {
        for edge in cdt.face(face).adjacent_edges() {
            if constraint[edge.as_undirected().fix().index()] {
                continue;
            }
            if let Some(neighbour) = edge.rev().face().as_inner() {
                set(neighbour.fix(), free, stack)?;
            }
        }
    }
    Ok(())
}

/// The free faces as polyanya's layer (the layout of polyanya's own
/// `Triangulation::as_layer`: triangles counter-clockwise, each vertex listing its polygons
/// around it, `u32::MAX` for the outside); `None` if no face is free.
/// The faces' labels are `spare.labels` ([`classify`]).
fn triangle_layer(
    cdt: &ConstrainedDelaunayTriangulation<Point2<f64>>,
    spare: &mut MeshBuffers,
) -> Option<Layer> {
    let face_to_polygon = &mut spare.face_to_polygon;
    face_to_polygon.clear();
    face_to_polygon.resize(cdt.num_all_faces(), u32::MAX);
    let mut polygons = std::mem::take(&mut spare.polygons);
    polygons.clear();
    for face in cdt.inner_faces() {
        if spare.labels[face.fix().index()] == Some(true) {
            face_to_polygon[face.fix().index()] = polygons.len() as u32;
            let mut corners = spare.lists.take(3);
            corners.extend(face.vertices().iter().map(|v| v.fix().index() as u32));
            polygons.push(Polygon::new(corners, false));
        }
    }
    if polygons.is_empty() {
        spare.polygons = polygons;
        return None;
    }
    let mut vertices = std::mem::take(&mut spare.vertices);
    vertices.clear();
    vertices.extend(cdt.vertices().map(|vertex| {
        // Room for the usual degree up front (a Delaunay vertex has six neighbours on
        // average): collecting the unsized circulator grew most of these lists twice.
        let mut around = spare.lists.take(8);
        around.extend(
            vertex
                .out_edges()
                .map(|edge| face_to_polygon[edge.face().fix().index()]),
        );
        match around.iter().position(|&p| p != u32::MAX) {
            None => {
                around.clear();
                around.push(u32::MAX);
            }
            Some(first) => {
                around.rotate_left(first);
                around.dedup();
            }
        }
        let p = vertex.position();
        Vertex::new(Vec2::new(p.x as f32, p.y as f32), around)
    }));
    let mut layer = Layer::default();
    layer.vertices = vertices;
    layer.polygons = polygons;
    Some(layer)
}

/// Polyanya's `Layer::merge_polygons` (0.18), decision for decision, on a fresh layer of
/// triangles: the largest polygons first, each joined with the first neighbour across its
/// edges that leaves it convex, the polygons renumbered as polyanya does.
///
/// Polyanya builds every candidate union and asks geo whether the whole of it is convex (a
/// third of the merge, with two allocations per candidate: the merge was a tenth of `L*`). The
/// union of two convex polygons on either side of their shared edge `e0 e1` is convex exactly
/// when its two new corners, at `e0` and at `e1`, do not turn clockwise (collinear allowed, as
/// geo's `is_ccw_convex`): every other corner is a corner of one of the two. So only those two
/// are tested, exactly ([`orientation`]). The test
/// `merging_equals_polyanyas_merge_on_generated_worlds` compares the two on generated worlds.
fn merge_polygons(layer: &mut Layer, spare: &mut MeshBuffers) {
    let Layer {
        vertices, polygons, ..
    } = layer;
    let MeshBuffers {
        lists: spare,
        order,
        parent,
        new_indexes,
        ..
    } = spare;
    order.clear();
    order.extend(
        polygons
            .iter()
            .enumerate()
            .map(|(i, polygon)| (i, area(polygon, vertices))),
    );
    // Polyanya's very sort (deterministic for the same input), so ties keep its order.
    order.sort_unstable_by(|(_, a), (_, b)| {
        a.partial_cmp(b)
            .unwrap_or(std::cmp::Ordering::Equal)
            .reverse()
    });
    let mut sets = UnionFind::new(parent, polygons.len());
    for &(index, _) in order.iter() {
        if sets.find(index) != index {
            continue;
        }
        let corners = polygons[index].vertices.len();
        for k in 0..corners {
            let (e0, e1) = (
                polygons[index].vertices[k],
                polygons[index].vertices[(k + 1) % corners],
            );
            let (Some(start), Some(end)) = (vertices.get(e0 as usize), vertices.get(e1 as usize))
            else {
                continue;
            };
            let Some(&other) = start
                .polygons
                .iter()
                .find(|&&p| p != u32::MAX && p != index as u32 && end.polygons.contains(&p))
            else {
                continue;
            };
            let other = other as usize;
            if sets.find(other) != other {
                continue;
            }
            let own = &polygons[index].vertices;
            let theirs = &polygons[other].vertices;
            // The shared edge runs e1 -> e0 in the other polygon.
            let (Some(at0), Some(at1)) = (
                theirs.iter().position(|&v| v == e0),
                theirs.iter().position(|&v| v == e1),
            ) else {
                continue;
            };
            let coords = |v: u32| vertices[v as usize].coords;
            let before_e0 = own[(k + corners - 1) % corners];
            let after_e1 = own[(k + 2) % corners];
            let after_e0 = theirs[(at0 + 1) % theirs.len()];
            let before_e1 = theirs[(at1 + theirs.len() - 1) % theirs.len()];
            let convex = orientation(coords(before_e0), coords(e0), coords(after_e0)) >= 0.0
                && orientation(coords(before_e1), coords(e1), coords(after_e1)) >= 0.0;
            if !convex {
                continue;
            }
            // Polyanya's order: from e1 around this polygon to e0, then around the other to e1.
            let mut joined = spare.take(corners + theirs.len() - 2);
            joined.extend(
                (0..corners)
                    .map(|i| own[(k + 1 + i) % corners])
                    .take_while(|&v| v != e0)
                    .chain(
                        (0..theirs.len())
                            .map(|i| theirs[(at0 + i) % theirs.len()])
                            .take_while(|&v| v != e1),
                    ),
            );
            sets.union(index, other);
            spare.keep(std::mem::replace(&mut polygons[index].vertices, joined));
            polygons[index].is_one_way = false;
            break;
        }
    }
    // Polyanya's renumbering, swaps included.
    new_indexes.clear();
    new_indexes.resize(polygons.len(), u32::MAX);
    let mut kept = 0;
    for i in 0..polygons.len() {
        let root = sets.find(i);
        if new_indexes[root] == u32::MAX {
            new_indexes[root] = kept;
            kept += 1;
        }
        if i == root {
            let j = new_indexes[root] as usize;
            if i != j {
                polygons.swap(i, j);
            }
        } else {
            new_indexes[i] = new_indexes[root];
        }
    }
    for merged in polygons.drain(kept as usize..) {
        spare.keep(merged.vertices);
    }
    for vertex in vertices.iter_mut() {
        for p in vertex.polygons.iter_mut() {
            if *p != u32::MAX {
                *p = new_indexes[*p as usize];
            }
        }
        vertex.polygons.dedup();
    }
}

/// A polygon's area as polyanya computes it (`f32`, relative to its first vertex), the order
/// of the merge.
fn area(polygon: &Polygon, vertices: &[Vertex]) -> f32 {
    let shift = vertices[polygon.vertices[0] as usize].coords;
    let n = polygon.vertices.len();
    let mut area = 0.0;
    for i in 0..n {
        let start = vertices[polygon.vertices[i] as usize].coords - shift;
        let end = vertices[polygon.vertices[(i + 1) % n] as usize].coords - shift;
        area += start.x * end.y - start.y * end.x;
    }
    area / 2.0
}

/// Twice the signed area of `a b c` (positive counter-clockwise), exact for the mesh's
/// vertices: they are grid points (integers of at most 2^24 times a power-of-two step), so
/// the differences and both products are exact in `f64` and the sign is the true one, as
/// geo's robust predicate gives it.
fn orientation(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    let (a, b, c) = (a.as_dvec2(), b.as_dvec2(), c.as_dvec2());
    (b.x - a.x) * (c.y - b.y) - (b.y - a.y) * (c.x - b.x)
}

/// Disjoint sets of polygons; a union hangs the second set's root under the first's, as
/// polyanya's, so the roots are polyanya's.
struct UnionFind<'a> {
    parent: &'a mut Vec<usize>,
}

impl<'a> UnionFind<'a> {
    /// `length` singletons, in `parent`'s memory.
    fn new(parent: &'a mut Vec<usize>, length: usize) -> Self {
        parent.clear();
        parent.extend(0..length);
        Self { parent }
    }

    fn find(&mut self, mut x: usize) -> usize {
        while self.parent[x] != x {
            self.parent[x] = self.parent[self.parent[x]];
            x = self.parent[x];
        }
        x
    }

    fn union(&mut self, x: usize, y: usize) {
        let (x, y) = (self.find(x), self.find(y));
        self.parent[y] = x;
    }
}

/// What dropped meshes leave for the next ones (`replan` builds a mesh at about every other
/// step): the index lists of their polygons and vertices (a few hundred small lists a mesh),
/// the outer lists of their layer, the subtraction's `Overlay` and the triangulation's working
/// arrays. Every buffer is emptied before it is used again, so no result depends on them.
#[derive(Default)]
pub(crate) struct MeshBuffers {
    lists: SpareLists,
    vertices: Vec<Vertex>,
    polygons: Vec<Polygon>,
    overlay: Option<Overlay>,
    handles: Vec<FixedVertexHandle>,
    free_left: Vec<FixedDirectedEdgeHandle>,
    constraint: Vec<bool>,
    labels: Vec<Option<bool>>,
    stack: Vec<(FixedFaceHandle<InnerTag>, bool)>,
    face_to_polygon: Vec<u32>,
    order: Vec<(usize, f32)>,
    parent: Vec<usize>,
    new_indexes: Vec<u32>,
    /// Whether the last triangulation took the ring edges as they were.
    #[cfg(test)]
    took_present: bool,
}

/// Buffers hold no state: a copy starts empty.
impl Clone for MeshBuffers {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl std::fmt::Debug for MeshBuffers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MeshBuffers")
            .field("spare_lists", &self.lists.0.len())
            .finish_non_exhaustive()
    }
}

/// Index lists of dropped meshes, for the next ones.
#[derive(Debug, Default)]
struct SpareLists(Vec<Vec<u32>>);

impl SpareLists {
    /// An empty list, with room for `capacity` if none is spare.
    fn take(&mut self, capacity: usize) -> Vec<u32> {
        self.0.pop().unwrap_or_else(|| Vec::with_capacity(capacity))
    }

    fn keep(&mut self, mut list: Vec<u32>) {
        list.clear();
        self.0.push(list);
    }
}

/// A navmesh for a few queries.
///
/// Polyanya's `bake` builds an R-tree of the polygons' bounding boxes to find the polygons a
/// query point is in; for the few queries `L*` or a `replan` step asks of a mesh, the tree
/// costs more than it saves (a fifth of `optimal_path`). Here the polygons at a point are found
/// by a scan instead, with polyanya's own containment test, kept to those whose bounding box
/// holds the point (the tree's filter): the same set the tree yields. Every answer is then
/// polyanya's: whether a point is on the mesh and which sample point is the closest one on it
/// depend only on that set being empty, and a search handed the one polygon a point is in
/// starts as polyanya's would. A path's end off the mesh (within polyanya's search distance)
/// is read as polyanya reads it: the first of its samples around the point that is in a
/// polygon names the polygon, and the search still starts at the point itself
/// ([`Navmesh::reading`]). A sample on an edge or a vertex is in several polygons, and which
/// one the search starts from is the tree's order: for that point the mesh is baked and
/// polyanya locates it itself.
#[derive(Debug, Clone)]
pub(crate) struct Navmesh {
    mesh: Mesh,
    baked: bool,
    /// Polyanya's search steps, restored at the bake; until then the mesh has one, so that
    /// `get_closest_points` looks at the point itself only.
    search_steps: u32,
    /// Points read so far (`L*` asks for the start and the goal three times each).
    located: Vec<(Vec2, Reading)>,
}

/// What polyanya's search starts from for a path's end: the polygons its point location finds
/// at the first of the point's samples (the point, then a half circle at the search distance)
/// that is in any.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Reading {
    /// No sample is in a polygon: polyanya finds no path.
    Off,
    /// Exactly one polygon: the search starts at the point, in it.
    One(Coords),
    /// Several polygons (an edge or a vertex): the tree's order picks one.
    Several,
}

impl Navmesh {
    fn new(mut mesh: Mesh) -> Self {
        let search_steps = mesh.search_steps();
        mesh.set_search_steps(1);
        Self {
            mesh,
            baked: false,
            search_steps,
            located: Vec::new(),
        }
    }

    /// The polygons the tree would find at `point` (unbaked only).
    fn polygons_at(&self, point: Vec2) -> impl Iterator<Item = Coords> + '_ {
        let layer = &self.mesh.layers[0];
        self.mesh
            .get_closest_points(point)
            .into_iter()
            .filter(move |found| {
                let polygon = &layer.polygons[found.polygon() as usize];
                let (min, max) = polygon.vertices.iter().fold(
                    (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)),
                    |(min, max), &v| {
                        let c = layer.vertices[v as usize].coords;
                        (min.min(c), max.max(c))
                    },
                );
                found.position() == point && point.cmpge(min).all() && point.cmple(max).all()
            })
    }

    /// How polyanya's search reads `point` as a path's end (`Mesh::candidate_polygons`: the
    /// point, then for each further step the samples of [`Navmesh::closest_point`] in its
    /// order), from the scan (unbaked only).
    fn reading(&mut self, point: Vec2) -> Reading {
        if let Some(&(_, known)) = self.located.iter().find(|(p, _)| *p == point) {
            return known;
        }
        let delta = self.mesh.search_delta();
        let mut reading = Reading::Off;
        'steps: for step in 0..self.search_steps {
            let sample = 10;
            for i in 0..=(sample * step) {
                // Hidden from constant folding, as polyanya's run-time angles.
                let angle = std::hint::black_box(
                    i as f32 * std::f32::consts::TAU / (sample * (step + 1)) as f32,
                );
                let (x, y) = angle.sin_cos();
                let at = if step == 0 {
                    point
                } else {
                    point + Vec2::new(x, y) * delta * step as f32
                };
                let found = {
                    let mut found = self.polygons_at(at);
                    match (found.next(), found.next()) {
                        (None, _) => None,
                        (Some(only), None) => Some(Some(only)),
                        (Some(_), Some(_)) => Some(None),
                    }
                };
                match found {
                    None => continue,
                    Some(None) => reading = Reading::Several,
                    Some(Some(only)) if step == 0 => reading = Reading::One(only),
                    Some(Some(only)) => reading = Reading::One(self.at_in(point, only.polygon())),
                }
                break 'steps;
            }
        }
        self.located.push((point, reading));
        reading
    }

    /// The point `point` (in no polygon) as polyanya's search starts from it in `polygon`.
    ///
    /// Polyanya makes such a point only in its own point location. Its `get_point_layer` keeps
    /// the point it is given and names the first polygon (in index order, unbaked) that its
    /// containment test accepts; that test also accepts points outside a polygon's bounding
    /// box (near a sharp corner, where it skips the edges it finds the point on), so for that
    /// one call the polygons are stand-ins that accept nothing, `polygon`'s a triangle around
    /// the point, and the layer's own are put back after it.
    fn at_in(&mut self, point: Vec2, polygon: u32) -> Coords {
        let layer = &mut self.mesh.layers[0];
        let first = layer.vertices.len() as u32;
        layer.vertices.extend(
            [
                Vec2::new(-1.0, -1.0),
                Vec2::new(1.0, -1.0),
                Vec2::new(0.0, 1.0),
            ]
            .map(|corner| Vertex::new(point + corner, Vec::new())),
        );
        // A corner beyond the vertices: polyanya's test rejects the polygon at once.
        let mut stand_ins = vec![Polygon::new(vec![u32::MAX], false); polygon as usize];
        stand_ins.push(Polygon::new(vec![first, first + 1, first + 2], false));
        let own = std::mem::replace(&mut layer.polygons, stand_ins);
        let found = self.mesh.get_point_layer(point);
        let layer = &mut self.mesh.layers[0];
        layer.polygons = own;
        layer.vertices.truncate(first as usize);
        debug_assert_eq!(found.len(), 1);
        debug_assert_eq!(found[0].polygon(), polygon);
        debug_assert_eq!(found[0].position(), point);
        found[0]
    }

    /// Whether any polygon holds `point` (unbaked only).
    fn holds(&self, point: Vec2) -> bool {
        self.polygons_at(point).next().is_some()
    }

    /// Polyanya's own point location from here on.
    fn bake(&mut self) -> &Mesh {
        if !self.baked {
            self.mesh.set_search_steps(self.search_steps);
            self.mesh.bake();
            self.baked = true;
        }
        &self.mesh
    }

    /// Whether `point` is on the mesh (`Mesh::point_in_mesh`: the point, or the point moved by
    /// the search distance along an axis or a diagonal, is in a polygon).
    pub(crate) fn point_in_mesh(&mut self, point: Vec2) -> bool {
        if self.baked {
            return self.mesh.point_in_mesh(point);
        }
        let delta = self.mesh.search_delta();
        AROUND
            .iter()
            .any(|&(x, y)| self.holds(point + Vec2::new(x * delta, y * delta)))
    }

    /// The shortest path (`Mesh::path`).
    pub(crate) fn path(&mut self, from: Vec2, to: Vec2) -> Option<polyanya::Path> {
        if self.baked {
            return self.mesh.path(from, to);
        }
        match (self.reading(from), self.reading(to)) {
            // Polyanya gives up on an end it cannot place.
            (Reading::Off, _) | (_, Reading::Off) => None,
            (Reading::One(from), Reading::One(to)) => self.mesh.path(from, to),
            _ => self.bake().path(from, to),
        }
    }

    /// The closest point of the mesh to `point` (`Mesh::get_closest_point`: the first of its
    /// samples, on circles of growing radius, that is in a polygon).
    pub(crate) fn closest_point(&mut self, point: Vec2) -> Option<Vec2> {
        if self.baked {
            return Some(self.mesh.get_closest_point(point)?.position());
        }
        let delta = self.mesh.search_delta();
        let sample = 10;
        (0..self.search_steps)
            .flat_map(|step| {
                (0..=(sample * step)).map(move |i| {
                    let angle = i as f32 * std::f32::consts::TAU / (sample * (step + 1)) as f32;
                    let (x, y) = angle.sin_cos();
                    point + Vec2::new(x, y) * delta * step as f32
                })
            })
            .find(|&q| self.holds(q))
    }

    /// Hands the mesh's lists to `spare` for the next mesh.
    pub(crate) fn recycle(self, spare: &mut MeshBuffers) {
        for mut layer in self.mesh.layers {
            for vertex in layer.vertices.drain(..) {
                spare.lists.keep(vertex.polygons);
            }
            for polygon in layer.polygons.drain(..) {
                spare.lists.keep(polygon.vertices);
            }
            spare.vertices = layer.vertices;
            spare.polygons = layer.polygons;
        }
    }

    /// The baked polyanya mesh.
    pub(crate) fn into_mesh(mut self) -> Mesh {
        self.bake();
        self.mesh
    }
}

/// The offsets (in search distances) `Mesh::point_in_mesh` tries, in its order.
const AROUND: [(f32, f32); 9] = [
    (0.0, 0.0),
    (1.0, 0.0),
    (1.0, 1.0),
    (0.0, 1.0),
    (-1.0, 1.0),
    (-1.0, 0.0),
    (-1.0, -1.0),
    (0.0, -1.0),
    (1.0, -1.0),
];

#[cfg(test)]
mod tests {
    use super::*;

    use crate::geometry::square_room as square;

    #[test]
    fn the_reading_of_path_ends_uses_polyanyas_defaults() {
        let mesh = Mesh::default();
        assert_eq!(mesh.search_delta(), SEARCH_DELTA);
        assert_eq!(mesh.search_steps(), SEARCH_STEPS);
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
        let mut mesh = free.mesh().unwrap().unwrap();
        assert!(mesh.point_in_mesh(Vec2::new(1.0, 1.0)));
        assert!(!mesh.point_in_mesh(Vec2::new(4.5, 5.0)));
        assert!(!mesh.point_in_mesh(Vec2::new(11.0, 5.0)));
    }

    #[test]
    fn a_shape_cutting_the_room_in_two_gives_two_components() {
        let wall = ConvexShape::edge_band(Vec2::new(5.0, -1.0), Vec2::new(5.0, 11.0), 0.5).unwrap();
        let free = FreeSpace::new(&square(10.0), &[wall]);
        assert_eq!(free.shapes.len(), 2);
        let (left, right) = (Vec2::new(2.0, 5.0), Vec2::new(8.0, 5.0));
        assert!(free.separates(left, right));
        assert!(!free.separates(left, Vec2::new(3.0, 1.0)));
        // Within SURELY_INSIDE of the wall's band (4.5..5.5), or in it: not decided.
        assert!(!free.separates(Vec2::new(4.49, 5.0), right));
        assert!(!free.separates(Vec2::new(5.0, 5.0), right));
        let mut mesh = free.mesh().unwrap().unwrap();
        assert!(mesh.point_in_mesh(Vec2::new(2.0, 5.0)));
        assert!(mesh.point_in_mesh(Vec2::new(8.0, 5.0)));
        assert!(
            mesh.path(Vec2::new(2.0, 5.0), Vec2::new(8.0, 5.0))
                .is_none()
        );
    }

    #[test]
    fn the_unbaked_navmesh_answers_as_the_baked_one() {
        // Discs and a band in a room; query points on a fine lattice (inside, on edges and
        // vertices of the lattice-aligned band, outside, within the search distance of the
        // mesh), against polyanya on the baked mesh.
        let mut shapes: Vec<ConvexShape> = (0..5)
            .map(|i| ConvexShape::circumscribing(Vec2::new(2.0 + 1.5 * i as f32, 5.0), 0.6))
            .collect();
        shapes.extend(ConvexShape::edge_band(
            Vec2::new(3.0, 8.0),
            Vec2::new(7.0, 8.0),
            0.25,
        ));
        let free = FreeSpace::new(&square(10.0), &shapes);
        let navmesh = free.mesh().unwrap().unwrap();
        let baked = navmesh.clone().into_mesh();
        let goal = Vec2::new(9.0, 1.0);
        let (mut on, mut closest, mut paths, mut off_paths) = (0, 0, 0, 0);
        for i in 0..=40 {
            for j in 0..=40 {
                let p = Vec2::new(-0.25, -0.25) + 0.25 * Vec2::new(i as f32, j as f32) * 1.03;
                let mut fresh = navmesh.clone();
                assert_eq!(fresh.point_in_mesh(p), baked.point_in_mesh(p), "{p}");
                on += usize::from(baked.point_in_mesh(p));
                let expected = baked.get_closest_point(p).map(|c| c.position());
                assert_eq!(fresh.closest_point(p), expected, "{p}");
                closest += usize::from(expected.is_some_and(|q| q != p));
                let mut fresh = navmesh.clone();
                let path = fresh.path(p, goal).map(|f| (f.path, f.length));
                assert_eq!(path, baked.path(p, goal).map(|f| (f.path, f.length)), "{p}");
                paths += usize::from(path.is_some());
                // From a point in no polygon, read from a sample around it without the tree.
                off_paths += usize::from(path.is_some() && !fresh.holds(p) && !fresh.baked);
                let back = fresh.path(goal, p).map(|f| (f.path, f.length));
                assert_eq!(back, baked.path(goal, p).map(|f| (f.path, f.length)), "{p}");
            }
        }
        // Every kind of answer was exercised.
        assert!(on > 1000 && on < 1681, "{on}");
        assert!(closest > 10, "{closest}");
        assert!(paths > 1000, "{paths}");
        assert!(off_paths > 10, "{off_paths}");
    }

    #[test]
    fn merging_equals_polyanyas_merge_on_generated_worlds() {
        // The meshes `L*` (32-gons) and `replan` (12-gons) triangulate, with the obstacles as
        // generated and grown into each other and the walls (as `replan` grows them).
        let spec = crate::spec::NavSpec::default();
        let radius = spec.agent.radius;
        let mut merged = 0;
        for seed in 0..30 {
            let world = crate::world::World::generate(&spec, seed).unwrap();
            let boundary = crate::planning::checked_boundary(&world, radius).unwrap();
            for (sides, grown) in [(32, 0.0), (12, 0.05), (12, 0.6)] {
                let mut shapes = super::super::shapes::wall_shapes_with(&boundary, radius, sides);
                shapes.extend(
                    crate::planning::obstacle_shapes_with(&world.obstacles, radius + grown, sides)
                        .unwrap(),
                );
                let Some(layer) = FreeSpace::new(&boundary, &shapes)
                    .triangles(&mut MeshBuffers::default())
                    .unwrap()
                else {
                    continue;
                };
                let mut ours = layer.clone();
                merge_polygons(&mut ours, &mut MeshBuffers::default());
                let mut theirs = layer.clone();
                theirs.merge_polygons();
                let case = format!("world {seed}, {sides} sides, grown {grown}");
                assert_eq!(ours.polygons, theirs.polygons, "{case}");
                assert_eq!(ours.vertices, theirs.vertices, "{case}");
                merged += layer.polygons.len() - ours.polygons.len();
            }
        }
        assert!(merged > 5000, "{merged}");
    }

    #[test]
    fn covered_wall_corners_leave_the_free_space_as_it_is() {
        // `L*`'s free space (32-gons) on generated worlds, and `replan`'s walls (12-gons grown
        // by its clearance), with and without the corner discs the bands cover.
        let spec = crate::spec::NavSpec::default();
        let radius = spec.agent.radius;
        let (mut dropped, mut corners) = (0, 0);
        for seed in 0..150 {
            let world = crate::world::World::generate(&spec, seed).unwrap();
            let boundary = crate::planning::checked_boundary(&world, radius).unwrap();
            for (sides, grown, obstacles) in [(32, 0.0, true), (12, 0.05, false)] {
                let (mut shapes, mut cutting) =
                    super::super::shapes::wall_shapes_cutting(&boundary, radius + grown, sides);
                if obstacles {
                    let discs = crate::planning::obstacle_shapes_with(
                        &world.obstacles,
                        radius + grown,
                        sides,
                    )
                    .unwrap();
                    cutting.extend(discs.iter().map(|_| true));
                    shapes.extend(discs);
                }
                let all = FreeSpace::new(&boundary, &shapes);
                let cut = FreeSpace::cut(&boundary, &shapes, |k| cutting[k]);
                assert_eq!(cut.grid, all.grid);
                assert_eq!(cut.shapes, all.shapes, "world {seed}, {sides} sides");
                dropped += cutting.iter().filter(|&&c| !c).count();
                corners += boundary.len();
            }
        }
        // Most corners of a random polygon are convex and not flat.
        assert!(2 * dropped > corners, "{dropped} of {corners}");
    }

    #[test]
    fn ring_edges_taken_as_they_are_give_the_constrained_layer() {
        // `replan`'s free spaces (12-gons grown into each other and the walls) on generated
        // worlds, triangulated with the present ring edges flagged here, and with every ring
        // edge added through spade.
        let spec = crate::spec::NavSpec::default();
        let radius = spec.agent.radius;
        let (mut layers, mut shortcut) = (0, 0);
        for seed in 0..40 {
            let world = crate::world::World::generate(&spec, seed).unwrap();
            let boundary = crate::planning::checked_boundary(&world, radius).unwrap();
            for grown in [0.05, 0.3, 0.6] {
                let mut shapes = super::super::shapes::wall_shapes_with(&boundary, radius, 12);
                shapes.extend(
                    crate::planning::obstacle_shapes_with(&world.obstacles, radius + grown, 12)
                        .unwrap(),
                );
                let free = FreeSpace::new(&boundary, &shapes);
                let mut spare = MeshBuffers::default();
                let ours = free.triangles_in(&mut spare, true).unwrap();
                shortcut += usize::from(spare.took_present);
                let theirs = free.triangles_in(&mut spare, false).unwrap();
                let case = format!("world {seed}, grown {grown}");
                let (Some(ours), Some(theirs)) = (ours, theirs) else {
                    panic!("{case}: no free face");
                };
                assert_eq!(ours.polygons, theirs.polygons, "{case}");
                assert_eq!(ours.vertices, theirs.vertices, "{case}");
                layers += 1;
            }
        }
        assert!(shortcut > 5 && shortcut < layers, "{shortcut} of {layers}");
    }

    #[test]
    fn rings_far_from_a_point_are_passed_over_without_changing_its_place() {
        let spec = crate::spec::NavSpec::default();
        let radius = spec.agent.radius;
        let (mut placed, mut unsure) = (0, 0);
        for seed in 0..20 {
            let world = crate::world::World::generate(&spec, seed).unwrap();
            let boundary = crate::planning::checked_boundary(&world, radius).unwrap();
            let mut shapes = super::super::shapes::wall_shapes_with(&boundary, radius, 12);
            shapes.extend(
                crate::planning::obstacle_shapes_with(&world.obstacles, radius + 0.05, 12).unwrap(),
            );
            let free = FreeSpace::new(&boundary, &shapes);
            let boxes = free.ring_boxes();
            // Points on a lattice over the world, and around every obstacle's shape.
            let points = (0..=60)
                .flat_map(|i| (0..=60).map(move |j| Vec2::new(i as f32, j as f32) * 0.25))
                .chain(shapes.iter().flat_map(|s| {
                    s.vertices
                        .iter()
                        .flat_map(|&v| [v, v + Vec2::splat(0.015), v - Vec2::splat(0.03)])
                }));
            for p in points {
                let place = free.place(p, &boxes);
                assert_eq!(place, free.place(p, &[]), "world {seed}, {p}");
                placed += usize::from(matches!(place, Place::In(_)));
                unsure += usize::from(place == Place::Unsure);
            }
        }
        assert!(
            placed > 1000 && unsure > 100,
            "{placed} in, {unsure} unsure"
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
        let mut mesh = free.mesh().unwrap().unwrap();
        let path = mesh.path(Vec2::new(1.0, 2.0), Vec2::new(6.0, 2.0)).unwrap();
        assert!(path.length > 5.0, "{}", path.length);
    }
}
