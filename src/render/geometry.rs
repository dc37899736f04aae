//! Scene geometry as the GPU reads it: a two-level acceleration structure, each level a uniform
//! grid, a BVH, a kd-tree or an octree ([`AccelChoice`]).
//!
//! The top level holds every bounded object — in a grid, spheres and triangles by exact
//! overlap and the others by their world-space bounds (a kd-tree's and an octree's leaves
//! likewise); in a BVH, each by its bounds; planes are
//! unbounded and tested apart. Each mesh is stored once, with its own structure in object
//! space; an instance is a transform plus a mesh, so a ray reaching an instance goes into
//! object space by M⁻¹ and walks the mesh's structure, and normals come back by (M⁻¹)ᵀ. All
//! grids share one cell array, all trees one node array, and both one reference array.
//!
//! The object records are the scene's objects in scene order, followed by the records that
//! some objects own: a CSG's leaves (its flattened postfix program, contiguous, each a
//! primitive placed in world space by its own transform) and a blob's components.
//!
//! A moving object (or each leaf of a moving CSG) always has an instance, the identity when its
//! parameters are in world space, and its motion is the instance record after that one
//! (`GpuInstance::motion`); its top-level bounds are swept over the shutter.

use glam::{Affine3A, DMat3, DMat4, DVec4, Vec3};

use crate::accel::kdtree::KdTree;
use crate::accel::octree::Octree;
use crate::accel::wide::{Bvh4, Bvh4Node, Bvh8, Bvh8Node, WideBvh, WideNode};
use crate::accel::{
    AccelChoice, AccelKind, Boxes, Bvh, BvhNode, Grid, GridStats, Primitives, Spheres, Triangles,
};
use crate::gpu::{GpuGrid, GpuInstance, GpuMaterial, GpuMesh, GpuObject, GpuTree, NO_INSTANCE};
use crate::scene::{Object, Scene, Shape};
use crate::shape::motion::motion_rows;
use crate::shape::{Kind, Motion};

/// What a scene puts on the GPU besides lights and the frame constants.
#[derive(Clone, Debug, Default)]
pub struct SceneGeometry {
    /// The scene's objects, then the CSG leaves and blob components they own.
    pub objects: Vec<GpuObject>,
    /// How many of `objects` are the scene's own (the top level's and the planes).
    pub scene_objects: usize,
    /// The most blob leaves of one CSG (0 without them).
    pub csg_blob_leaves: u32,
    /// Indices of the plane objects.
    pub planes: Vec<u32>,
    pub meshes: Vec<GpuMesh>,
    pub instances: Vec<GpuInstance>,
    /// The scene's materials followed by every mesh's MTL materials.
    pub materials: Vec<GpuMaterial>,
    /// Every mesh's vertex positions (w = 1), then every mesh's vertex triplets
    /// ([`GpuMesh::triplet_base`], `append_triplets`).
    pub positions: Vec<[f32; 4]>,
    /// Each mesh's vertex normals, by the same index as its vertex positions.
    pub normals: Vec<[f32; 4]>,
    /// Vertex indices (relative to the mesh's first vertex) and MTL material slot.
    pub triangles: Vec<[u32; 4]>,
    pub cells: Vec<[u32; 2]>,
    pub references: Vec<u32>,
    /// Every tree's nodes, as 16-byte words (a BVH node is two).
    pub nodes: Vec<[u32; 4]>,
    /// The kinds of the two levels.
    pub accels: AccelChoice,
    /// The top level: its grid when [`AccelChoice::top`] is a grid, else its tree.
    pub top_grid: GpuGrid,
    pub top_tree: GpuTree,
    pub stats: GeometryStats,
}

/// The [`AccelStats`] of a tree of kind `$kind` from its build statistics, which share these
/// fields (`BvhStats`, `KdTreeStats`, `OctreeStats`).
macro_rules! tree_stats {
    ($kind:expr, $stats:expr) => {{
        let s = $stats;
        AccelStats {
            kind: $kind,
            build_seconds: s.build_seconds,
            primitives: s.primitives,
            bytes: s.bytes,
            nodes: s.nodes,
            references: s.references,
            depth: s.max_depth,
        }
    }};
}

/// What building one acceleration structure did, whatever its kind.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AccelStats {
    pub kind: AccelKind,
    /// Wall time of the build.
    pub build_seconds: f64,
    /// Primitives offered.
    pub primitives: usize,
    /// Bytes the kernels read for it: cells or nodes, and references.
    pub bytes: usize,
    /// Grid cells, or tree nodes.
    pub nodes: usize,
    /// Entries in the reference array.
    pub references: usize,
    /// The deepest leaf's level (0 for a grid).
    pub depth: usize,
}

impl AccelStats {
    fn grid(stats: &GridStats, resolution: [u32; 3]) -> AccelStats {
        AccelStats {
            kind: AccelKind::Grid,
            build_seconds: stats.build_seconds,
            primitives: stats.primitives,
            bytes: stats.bytes,
            nodes: resolution.iter().map(|&r| r as usize).product(),
            references: stats.references,
            depth: 0,
        }
    }

    /// Bytes per primitive offered (0 without primitives).
    pub fn bytes_per_primitive(&self) -> f64 {
        if self.primitives == 0 {
            0.0
        } else {
            self.bytes as f64 / self.primitives as f64
        }
    }
}

/// What building the acceleration structures did.
#[derive(Clone, Debug, Default)]
pub struct GeometryStats {
    /// The kinds of the two levels.
    pub accels: AccelChoice,
    /// The top level and each mesh's structure, whatever their kinds (meshes in
    /// `Scene::meshes` order).
    pub top_accel: AccelStats,
    pub mesh_accels: Vec<AccelStats>,
    /// The grids' own figures, where a level is a grid (default records where it is not).
    pub top_grid: GridStats,
    /// Cells per axis of the top-level grid.
    pub top_resolution: [u32; 3],
    /// One per mesh, in `Scene::meshes` order.
    pub mesh_grids: Vec<GridStats>,
    /// Cells per axis of each mesh's grid.
    pub mesh_resolutions: Vec<[u32; 3]>,
    pub triangles: usize,
    pub instances: usize,
}

impl SceneGeometry {
    /// The `SPEC_SCENE_KINDS` bits of the scene's objects: their kinds, meshes included,
    /// whether an analytic one is transformed or any moves, and whether the top level holds
    /// an object crossed whole.
    pub fn scene_kinds(&self) -> u32 {
        use crate::gpu::{OBJECT_BLOB, OBJECT_CSG, OBJECT_MESH, OBJECT_PLANE};
        let moving = if self.instances.iter().any(|i| i.motion != 0) {
            crate::gpu::SCENE_KINDS_MOVING | crate::gpu::SCENE_KINDS_TRANSFORMED
        } else {
            0
        };
        // CSG leaves and blob components are crossed by their owner's sweep, planes apart
        // from the top level, meshes triangle by triangle.
        let crossed = if self.objects[..self.scene_objects]
            .iter()
            .any(|o| ![OBJECT_PLANE, OBJECT_MESH, OBJECT_CSG, OBJECT_BLOB].contains(&o.kind))
        {
            crate::gpu::SCENE_KINDS_CROSSED
        } else {
            0
        };
        let one_mesh = if self.one_mesh().is_some() {
            crate::gpu::SCENE_KINDS_ONE_MESH
        } else {
            0
        };
        moving
            | crossed
            | one_mesh
            | self.objects.iter().fold(0, |bits, o| {
                // A mesh instance always has an instance record; TRANSFORMED is about
                // the analytic objects'.
                let transformed = if o.kind != crate::gpu::OBJECT_MESH && o.instance != NO_INSTANCE
                {
                    crate::gpu::SCENE_KINDS_TRANSFORMED
                } else {
                    0
                };
                bits | (1 << o.kind) | transformed
            })
    }

    /// The object that is the scene's one mesh instance, where it has exactly one: the queries
    /// then walk its mesh before the top level, and the top level's walk passes over it
    /// ([`SCENE_KINDS_ONE_MESH`](crate::gpu::SCENE_KINDS_ONE_MESH)).
    pub fn one_mesh(&self) -> Option<u32> {
        let mut meshes = (0..self.scene_objects as u32)
            .filter(|&i| self.objects[i as usize].kind == crate::gpu::OBJECT_MESH);
        match (meshes.next(), meshes.next()) {
            (Some(i), None) => Some(i),
            _ => None,
        }
    }

    /// Whether the top level holds the scene's one mesh instance and nothing else (planes are
    /// tested apart from it): its walk is then skipped.
    pub fn top_is_one_mesh(&self) -> bool {
        self.one_mesh().is_some()
            && self.objects[..self.scene_objects]
                .iter()
                .all(|o| [crate::gpu::OBJECT_MESH, crate::gpu::OBJECT_PLANE].contains(&o.kind))
    }

    /// The `SPEC_TRANSFORMED_KINDS` bits: the analytic kinds of the records (CSG leaves
    /// included) that carry an instance record, a transform or a motion.
    pub fn transformed_kinds(&self) -> u32 {
        self.objects
            .iter()
            .filter(|o| o.kind != crate::gpu::OBJECT_MESH && o.instance != NO_INSTANCE)
            .fold(0, |bits, o| bits | 1 << o.kind)
    }

    /// The geometry as it stands at time `t`: every moving instance replaced by its static
    /// transform at `t` (composed in f64), with the same records and grids — for CPU
    /// references of motion blur, which the kernels match to rounding (they apply the motion
    /// and the instance's own transform one after the other).
    pub fn at_time(&self, t: f32) -> SceneGeometry {
        let mut g = self.clone();
        for i in 0..g.instances.len() {
            let motion = g.instances[i].motion as usize;
            if motion == 0 {
                continue;
            }
            let [velocity, origin, axis] = self.instances[motion].world_to_object;
            let displacement = Motion {
                translate: Vec3::new(velocity[0], velocity[1], velocity[2]),
                axis: Vec3::new(axis[0], axis[1], axis[2]),
                radians: velocity[3],
            }
            .displacement_f64(
                Vec3::new(origin[0], origin[1], origin[2]).as_dvec3(),
                t as f64,
            );
            let inst = &mut g.instances[i];
            let row = |r: [f32; 4]| DVec4::from(r.map(f64::from));
            let w = inst.world_to_object.map(row);
            let world_to_object = DMat4::from_cols(w[0], w[1], w[2], DVec4::W).transpose()
                * DMat4::from(displacement.inverse());
            let n = inst.normal_to_world.map(row);
            let normal = displacement.matrix3
                * DMat3::from_cols(n[0].truncate(), n[1].truncate(), n[2].truncate()).transpose();
            for r in 0..3 {
                inst.world_to_object[r] = world_to_object.row(r).as_vec4().to_array();
                inst.normal_to_world[r] = normal.row(r).as_vec3().extend(0.0).to_array();
            }
            inst.motion = 0;
        }
        g
    }

    /// Bytes of every array, for statistics.
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(self.objects.as_slice())
            + std::mem::size_of_val(self.planes.as_slice())
            + std::mem::size_of_val(self.meshes.as_slice())
            + std::mem::size_of_val(self.instances.as_slice())
            + std::mem::size_of_val(self.positions.as_slice())
            + std::mem::size_of_val(self.normals.as_slice())
            + std::mem::size_of_val(self.triangles.as_slice())
            + std::mem::size_of_val(self.cells.as_slice())
            + std::mem::size_of_val(self.references.as_slice())
            + std::mem::size_of_val(self.nodes.as_slice())
    }

    /// What keeps the kernels from walking one of the trees, if anything: the BVH walks pack a
    /// node's child or first reference into 29 bits of a stack word
    /// ([`MAX_PACKED_INDEX`](crate::accel::bvh::MAX_PACKED_INDEX)).
    ///
    /// The wide BVHs' walks also need every coordinate of its boxes, and the eye's (`eye`,
    /// for the top level), within ±[`MAX_COORDINATE`](crate::accel::wide::MAX_COORDINATE).
    pub fn tree_limit_error(&self, eye: Vec3) -> Option<String> {
        let limit = crate::accel::bvh::MAX_PACKED_INDEX;
        let reach = crate::accel::wide::MAX_COORDINATE;
        let far = |v: [f32; 4]| v[..3].iter().map(|c| c.abs()).fold(0.0f32, f32::max);
        let wide = |kind| matches!(kind, AccelKind::Bvh4 | AccelKind::Bvh8);
        let top = wide(self.accels.top).then_some(&self.top_tree);
        let meshes = self.meshes.iter().filter(|_| wide(self.accels.mesh));
        for (i, tree) in top.into_iter().chain(meshes.map(|m| &m.tree)).enumerate() {
            let extent = far(tree.min).max(far(tree.max));
            let extent = if i == 0 && top.is_some() {
                extent.max(far(eye.extend(0.0).to_array()))
            } else {
                extent
            };
            if extent > reach {
                return Some(format!(
                    "the wide BVHs' walks need coordinates within ±{reach:e}, and the scene \
                     reaches {extent:e}; give --accel bvh"
                ));
            }
        }
        let trees = std::iter::once((
            "the top-level BVH".to_string(),
            self.accels.top,
            &self.top_tree,
        ))
        .chain(
            self.meshes
                .iter()
                .enumerate()
                .map(|(i, m)| (format!("the BVH of mesh {i}"), self.accels.mesh, &m.tree)),
        );
        for (what, kind, tree) in trees {
            let ends: Vec<usize> = match kind {
                AccelKind::Bvh => self
                    .bvh_nodes(tree)
                    .iter()
                    .filter(|n| n.is_leaf())
                    .map(|n| n.left_or_first as usize + n.count as usize)
                    .collect(),
                AccelKind::Bvh4 => leaf_ends(self.tree_nodes::<Bvh4Node>(tree)),
                AccelKind::Bvh8 => leaf_ends(self.tree_nodes::<Bvh8Node>(tree)),
                AccelKind::Grid | AccelKind::KdTree | AccelKind::Octree => continue,
            };
            let nodes = tree.nodes[1] as usize;
            if nodes >= limit {
                return Some(format!(
                    "{what} has {nodes} nodes, above the BVH walk's limit of {} (29-bit node \
                     indices)",
                    limit - 1
                ));
            }
            if let Some(end) = ends.into_iter().max().filter(|&end| end > limit) {
                return Some(format!(
                    "{what} has {end} references, above the BVH walk's limit of {limit} \
                     (29-bit reference indices)"
                ));
            }
        }
        None
    }

    /// The nodes of `tree`, as the BVH walk reads them.
    pub fn bvh_nodes(&self, tree: &GpuTree) -> &[BvhNode] {
        let first = tree.nodes[0] as usize;
        let words = 2 * tree.nodes[1] as usize;
        self.nodes
            .get(first..first + words)
            .map_or(&[], bytemuck::cast_slice)
    }

    /// The nodes of a kd-tree, octree or wide BVH `tree` (16 bytes each, or a multiple), as
    /// its walk reads them.
    pub fn tree_nodes<T: bytemuck::Pod>(&self, tree: &GpuTree) -> &[T] {
        let first = tree.nodes[0] as usize;
        let words = tree.nodes[1] as usize * std::mem::size_of::<T>() / 16;
        self.nodes
            .get(first..first + words)
            .map_or(&[], bytemuck::cast_slice)
    }

    /// The references of `tree`, indexed as its leaves index them.
    pub fn tree_references(&self, tree: &GpuTree) -> &[u32] {
        self.references.get(tree.nodes[2] as usize..).unwrap_or(&[])
    }
}

/// The bounded objects of a scene as grid primitives: spheres and triangles in world space by
/// their exact overlap, everything else by its world bounds.
struct SceneObjects<'a> {
    objects: &'a [GpuObject],
    bounds: Vec<Option<(Vec3, Vec3)>>,
    /// What testing one of them costs the kernels ([`object_test_cost`]).
    test_cost: f32,
}

/// What the kernels pay to test one top-level object of a scene whose records (CSG leaves
/// included) hold the kinds `kinds` (bit `1 << code` each), in triangle tests. The queries test
/// each object the top level yields with the code of every kind the scene holds, and SIMD
/// implementations run all of it under a mask, whatever the object's own kind: the cost is
/// the scene's, summed over its kinds, on top of what any candidate costs the query (its
/// record's loads, the dispatch, the comparison with the best hit so far). The weights are in
/// triangle tests (a BVH node visit being two): four for any candidate, one for each kind
/// crossed in closed form, four for the torus's quartic, eight for a mesh instance's walk and
/// for the swept kinds (a CSG's passes over its leaves, a blob's root search). They are
/// estimates, set by measurement on the render suite (docs/BENCHMARKS.md): with them the BVH
/// over a scene's objects makes leaves of one object but where objects overlap much.
pub(crate) fn object_test_cost(kinds: u32) -> f32 {
    use crate::gpu::{
        OBJECT_BLOB, OBJECT_CSG, OBJECT_KIND_COUNT, OBJECT_MESH, OBJECT_PLANE, OBJECT_TORUS,
    };
    let cost: u32 = (0..OBJECT_KIND_COUNT)
        .filter(|&k| kinds & 1 << k != 0)
        .map(|k| match k {
            OBJECT_PLANE => 0,
            OBJECT_TORUS => 4,
            OBJECT_CSG | OBJECT_BLOB | OBJECT_MESH => 8,
            _ => 1,
        })
        .sum();
    (OBJECT_CANDIDATE_COST + cost) as f32
}

/// What any top-level candidate costs a query, in triangle tests ([`object_test_cost`]).
const OBJECT_CANDIDATE_COST: u32 = 4;

impl Primitives for SceneObjects<'_> {
    fn len(&self) -> usize {
        self.objects.len()
    }

    fn bounds(&self, i: usize) -> Option<(Vec3, Vec3)> {
        self.bounds[i]
    }

    fn test_cost(&self) -> f32 {
        self.test_cost
    }

    fn overlaps(&self, i: usize, lo: Vec3, hi: Vec3) -> bool {
        let o = &self.objects[i];
        let xyz = |v: [f32; 4]| Vec3::new(v[0], v[1], v[2]);
        let world = o.instance == NO_INSTANCE;
        match Kind::from_code(o.kind) {
            Some(Kind::Sphere) if world => Spheres {
                spheres: &[(xyz(o.a), o.a[3])],
            }
            .overlaps(0, lo, hi),
            Some(Kind::Triangle) if world => Triangles {
                positions: &[xyz(o.a), xyz(o.b), xyz(o.c)],
                triangles: &[[0, 1, 2]],
            }
            .overlaps(0, lo, hi),
            _ => match self.bounds[i] {
                Some(b) => Boxes { boxes: &[b] }.overlaps(0, lo, hi),
                None => false,
            },
        }
    }
}

/// Appends a grid's cells and references to the shared arrays and describes it for the GPU.
pub(crate) fn append_grid(
    grid: &Grid,
    cells: &mut Vec<[u32; 2]>,
    references: &mut Vec<u32>,
) -> GpuGrid {
    let gpu = GpuGrid {
        min: grid.min.extend(0.0).to_array(),
        max: grid.max.extend(0.0).to_array(),
        cell_size: grid.cell_size.extend(0.0).to_array(),
        resolution: [
            grid.resolution[0],
            grid.resolution[1],
            grid.resolution[2],
            cells.len() as u32,
        ],
        reference_base: [references.len() as u32, 0, 0, 0],
    };
    cells.extend_from_slice(&grid.cells);
    references.extend_from_slice(&grid.references);
    gpu
}

/// The shared arrays structures are appended to.
struct AccelArrays<'a> {
    cells: &'a mut Vec<[u32; 2]>,
    references: &'a mut Vec<u32>,
    nodes: &'a mut Vec<[u32; 4]>,
}

/// Builds the structure of kind `kind` over `prims` and appends it to the shared arrays `g`:
/// its grid record or its tree record (the other left empty), and what the build did.
fn build_level(
    g: AccelArrays<'_>,
    kind: AccelKind,
    prims: &impl Primitives,
    density: f32,
) -> (GpuGrid, GpuTree, AccelStats, Option<(GridStats, [u32; 3])>) {
    let (mut grid_record, mut tree_record) = (GpuGrid::default(), GpuTree::default());
    let (stats, grid) = match kind {
        AccelKind::Grid => {
            let (grid, stats) = Grid::build(prims, density);
            grid_record = append_grid(&grid, g.cells, g.references);
            (
                AccelStats::grid(&stats, grid.resolution),
                Some((stats, grid.resolution)),
            )
        }
        AccelKind::Bvh => {
            let (bvh, stats) = Bvh::build(prims);
            tree_record = append_bvh(&bvh, g.nodes, g.references);
            (tree_stats!(kind, stats), None)
        }
        AccelKind::Bvh4 => {
            let (tree, stats) = Bvh4::build(prims);
            tree_record = append_wide(&tree, g);
            (tree_stats!(kind, stats), None)
        }
        AccelKind::Bvh8 => {
            let (tree, stats) = Bvh8::build(prims);
            tree_record = append_wide(&tree, g);
            (tree_stats!(kind, stats), None)
        }
        AccelKind::KdTree => {
            let (tree, stats) = KdTree::build(prims);
            tree_record = tree.record(g.nodes.len() as u32, g.references.len() as u32);
            g.nodes.extend_from_slice(bytemuck::cast_slice(&tree.nodes));
            g.references.extend_from_slice(&tree.references);
            (tree_stats!(kind, stats), None)
        }
        AccelKind::Octree => {
            let (tree, stats) = Octree::build(prims);
            tree_record = tree.record(g.nodes.len() as u32, g.references.len() as u32);
            g.nodes.extend_from_slice(bytemuck::cast_slice(&tree.nodes));
            g.references.extend_from_slice(&tree.references);
            (tree_stats!(kind, stats), None)
        }
    };
    (grid_record, tree_record, stats, grid)
}

/// Appends a wide BVH's nodes and references to the shared arrays and describes it for the GPU.
fn append_wide<N: WideNode>(tree: &WideBvh<N>, g: AccelArrays<'_>) -> GpuTree {
    let record = tree.record(g.nodes.len() as u32, g.references.len() as u32);
    g.nodes.extend_from_slice(bytemuck::cast_slice(&tree.nodes));
    g.references.extend_from_slice(&tree.references);
    record
}

/// One past the last reference of each leaf of a wide BVH's `nodes`.
fn leaf_ends<N: WideNode>(nodes: &[N]) -> Vec<usize> {
    nodes
        .iter()
        .flat_map(|n| n.leaves())
        .map(|(first, count)| first as usize + count as usize)
        .collect()
}

/// Appends a BVH's nodes and references to the shared arrays and describes it for the GPU.
pub(crate) fn append_bvh(
    bvh: &Bvh,
    nodes: &mut Vec<[u32; 4]>,
    references: &mut Vec<u32>,
) -> GpuTree {
    let (lo, hi) = bvh
        .nodes
        .first()
        .map_or(([0.0; 3], [0.0; 3]), |root| (root.lo, root.hi));
    let tree = GpuTree {
        min: [lo[0], lo[1], lo[2], 0.0],
        max: [hi[0], hi[1], hi[2], 0.0],
        nodes: [
            nodes.len() as u32,
            bvh.nodes.len() as u32,
            references.len() as u32,
            bvh.depth() as u32,
        ],
    };
    nodes.extend_from_slice(bytemuck::cast_slice(&bvh.nodes));
    references.extend_from_slice(&bvh.references);
    tree
}

fn rows(m: glam::Mat3A, t: Vec3) -> [[f32; 4]; 3] {
    let r = |i: usize| [m.x_axis[i], m.y_axis[i], m.z_axis[i], t[i]];
    [r(0), r(1), r(2)]
}

/// The GPU record of an object's transform (`mesh` for mesh instances, else unused).
fn instance(transform: Affine3A, mesh: u32, object: u32, use_mesh_materials: bool) -> GpuInstance {
    let inverse = transform.inverse();
    // (M⁻¹)ᵀ: row i is column i of M⁻¹.
    let normal = inverse.matrix3.transpose();
    GpuInstance {
        world_to_object: rows(inverse.matrix3, inverse.translation.into()),
        normal_to_world: rows(normal, Vec3::ZERO),
        mesh,
        object,
        use_mesh_materials: use_mesh_materials as u32,
        motion: 0,
    }
}

/// How a record moves: the motion of its top-level object and that object's origin.
type Moving = Option<(Motion, Vec3)>;

/// The records objects own, stored after the scene's objects from index `base`.
struct Owned {
    base: u32,
    records: Vec<GpuObject>,
}

impl Owned {
    /// Reserves `n` consecutive records; returns the first one's index.
    fn reserve(&mut self, n: usize) -> u32 {
        let first = self.base + self.records.len() as u32;
        self.records
            .extend(std::iter::repeat_n(GpuObject::default(), n));
        first
    }
}

/// The record of a primitive, mesh instance or blob (not a CSG) stored at `index`: its
/// transform becomes an instance, and a blob's components go to `owned`.
fn record(
    object: &Object,
    moving: Moving,
    index: u32,
    instances: &mut Vec<GpuInstance>,
    owned: &mut Owned,
) -> GpuObject {
    let (mut o, to_world) = match &object.shape {
        Shape::Blob(blob) => {
            let first = owned.reserve(blob.components.len());
            for (k, c) in blob.components.iter().enumerate() {
                owned.records[(first - owned.base) as usize + k] = GpuObject {
                    a: c.center.extend(c.radius).to_array(),
                    b: [c.strength, 1.0 / (c.radius * c.radius), 0.0, 0.0],
                    kind: crate::gpu::OBJECT_BLOB,
                    material: object.material,
                    instance: NO_INSTANCE,
                    ..Default::default()
                };
            }
            let o = GpuObject {
                a: [
                    blob.threshold,
                    f32::from_bits(first),
                    f32::from_bits(blob.components.len() as u32),
                    0.0,
                ],
                kind: crate::gpu::OBJECT_BLOB,
                material: object.material,
                instance: NO_INSTANCE,
                ..Default::default()
            };
            (
                o,
                (object.transform != Affine3A::IDENTITY).then_some(object.transform),
            )
        }
        _ => super::pack::object(object),
    };
    let to_world = match (to_world, moving) {
        (None, Some(_)) => Some(Affine3A::IDENTITY),
        (to_world, _) => to_world,
    };
    if let Some(transform) = to_world {
        let (mesh, use_mesh_materials) = match object.shape {
            Shape::Mesh {
                mesh,
                use_mesh_materials,
            } => (mesh, use_mesh_materials),
            _ => (NO_INSTANCE, false),
        };
        o.instance = instances.len() as u32;
        let mut placed = instance(transform, mesh, index, use_mesh_materials);
        if let Some((motion, origin)) = moving {
            placed.motion = o.instance + 1;
            instances.push(placed);
            instances.push(GpuInstance {
                world_to_object: motion_rows(&motion, origin),
                object: index,
                ..Default::default()
            });
        } else {
            instances.push(placed);
        }
    }
    o
}

/// Appends the vertex triplets that the ray queries test a mesh's triangles from: for each
/// triangle, its three object-space positions, one load each. The triangle's index is split
/// over the first two positions' w, as its index ÷ 4096 and its index mod 4096: whole floats,
/// exact for any u32 (`mesh_triplet_triangle` in glsl/common/queries.glsl). Its MTL slot is
/// in the third's w, exact below [`MAX_MATERIALS`](crate::scene::mesh::MAX_MATERIALS).
///
/// `order` is the mesh structure's references where each triangle is referenced once
/// ([`AccelKind::references_once`]): the triplets follow them, so that a walk finds a
/// candidate's triplet from its reference's position, with no fetch. Without it they follow the
/// triangles, and a walk fetches the reference first.
fn append_triplets(
    mesh: &crate::scene::Mesh,
    order: Option<&[u32]>,
    positions: &mut Vec<[f32; 4]>,
) {
    let all: Vec<u32>;
    let order = match order {
        Some(order) => order,
        None => {
            all = (0..mesh.triangles.len() as u32).collect();
            &all
        }
    };
    positions.reserve(3 * order.len());
    for &tri in order {
        let t = mesh.triangles[tri as usize];
        let slot = mesh
            .triangle_materials
            .get(tri as usize)
            .copied()
            .unwrap_or(0);
        let w = [(tri >> 12) as f32, (tri & 4095) as f32, slot as f32];
        for k in 0..3 {
            positions.push(mesh.positions[t[k] as usize].extend(w[k]).to_array());
        }
    }
}

/// Builds every acceleration structure, of the kinds `accels` says, and flattens the scene for
/// upload; `density` is the grids' λ.
pub fn build(scene: &Scene, density: f32, accels: AccelChoice) -> SceneGeometry {
    let mut g = SceneGeometry {
        materials: super::pack::materials(&scene.materials),
        accels,
        ..Default::default()
    };
    g.stats.accels = accels;
    let mut triplets = Vec::new();
    for mesh in &scene.meshes {
        let triangles = Triangles {
            positions: &mesh.positions,
            triangles: &mesh.triangles,
        };
        let first_reference = g.references.len();
        let arrays = AccelArrays {
            cells: &mut g.cells,
            references: &mut g.references,
            nodes: &mut g.nodes,
        };
        let (gpu_grid, gpu_tree, accel_stats, grid) =
            build_level(arrays, accels.mesh, &triangles, density);
        g.stats.mesh_accels.push(accel_stats);
        let (stats, resolution) = grid.unwrap_or_default();
        let material_base = if mesh.materials.is_empty() {
            u32::MAX
        } else {
            let base = g.materials.len() as u32;
            g.materials.extend(super::pack::materials(&mesh.materials));
            base
        };
        // Counted from the first triplet until they follow the vertices below.
        let triplet_base = triplets.len() as u32;
        let order = accels
            .mesh
            .references_once()
            .then(|| &g.references[first_reference..]);
        append_triplets(mesh, order, &mut triplets);
        g.meshes.push(GpuMesh {
            grid: gpu_grid,
            tree: gpu_tree,
            vertex_base: g.positions.len() as u32,
            triangle_base: g.triangles.len() as u32,
            material_base,
            has_normals: (!mesh.normals.is_empty()) as u32,
            triplet_base,
            ..Default::default()
        });
        g.positions
            .extend(mesh.positions.iter().map(|p| p.extend(1.0).to_array()));
        if mesh.normals.is_empty() {
            g.normals
                .extend(std::iter::repeat_n([0.0; 4], mesh.positions.len()));
        } else {
            g.normals
                .extend(mesh.normals.iter().map(|n| n.extend(0.0).to_array()));
        }
        g.triangles
            .extend(mesh.triangles.iter().enumerate().map(|(i, t)| {
                let material = mesh.triangle_materials.get(i).copied().unwrap_or(0);
                [t[0], t[1], t[2], material]
            }));
        g.stats.triangles += mesh.triangles.len();
        g.stats.mesh_grids.push(stats);
        g.stats.mesh_resolutions.push(resolution);
    }
    // Every mesh's triplets follow every mesh's vertices, whose normals share their indices.
    let vertices = g.positions.len() as u32;
    for m in &mut g.meshes {
        m.triplet_base += vertices;
    }
    g.positions.append(&mut triplets);

    let mut owned = Owned {
        base: scene.objects.len() as u32,
        records: Vec::new(),
    };
    for (i, object) in scene.objects.iter().enumerate() {
        let moving = object
            .motion
            .map(|m| (m, Vec3::from(object.transform.translation)));
        if let Shape::Plane(_) = object.shape {
            g.planes.push(i as u32);
        }
        let o = match &object.shape {
            Shape::Csg(csg) => {
                let leaves = csg.flatten();
                let blobs = leaves
                    .iter()
                    .filter(|leaf| matches!(leaf.object.shape, Shape::Blob(_)))
                    .count();
                g.csg_blob_leaves = g.csg_blob_leaves.max(blobs as u32);
                // The leaves first, contiguous; a blob leaf's components follow them.
                let first = owned.reserve(leaves.len());
                // The leaves of each kind, as masks (b, c, d of the CSG's record).
                let mut kind_leaves = [0u32; crate::gpu::OBJECT_KIND_COUNT as usize];
                for (k, leaf) in leaves.iter().enumerate() {
                    let placed = Object {
                        transform: object.transform * leaf.object.transform,
                        ..leaf.object.clone()
                    };
                    let index = first + k as u32;
                    let mut record = record(&placed, moving, index, &mut g.instances, &mut owned);
                    record.program = leaf.program();
                    kind_leaves[record.kind as usize] |= 1 << k;
                    owned.records[(index - owned.base) as usize] = record;
                }
                let masks =
                    |k: usize| std::array::from_fn(|j| f32::from_bits(kind_leaves[4 * k + j]));
                let table = crate::shape::csg::Csg::truth_table(&leaves).unwrap_or(0);
                GpuObject {
                    a: [
                        f32::from_bits(first),
                        f32::from_bits(leaves.len() as u32),
                        f32::from_bits(table as u32),
                        f32::from_bits((table >> 32) as u32),
                    ],
                    b: masks(0),
                    c: masks(1),
                    d: masks(2),
                    kind: crate::gpu::OBJECT_CSG,
                    material: object.material,
                    instance: NO_INSTANCE,
                    ..Default::default()
                }
            }
            _ => record(object, moving, i as u32, &mut g.instances, &mut owned),
        };
        g.objects.push(o);
    }
    g.scene_objects = g.objects.len();
    g.objects.extend(owned.records);
    // Each moving instance is followed by its motion record, which is no instance itself.
    g.stats.instances = g.instances.len() - g.instances.iter().filter(|i| i.motion != 0).count();

    let top = SceneObjects {
        objects: &g.objects[..scene.objects.len()],
        bounds: (0..scene.objects.len())
            .map(|i| scene.object_bounds(i))
            .collect(),
        test_cost: object_test_cost(g.scene_kinds()),
    };
    let arrays = AccelArrays {
        cells: &mut g.cells,
        references: &mut g.references,
        nodes: &mut g.nodes,
    };
    let (top_grid, top_tree, top_stats, grid) = build_level(arrays, accels.top, &top, density);
    (g.top_grid, g.top_tree, g.stats.top_accel) = (top_grid, top_tree, top_stats);
    if let Some((stats, resolution)) = grid {
        (g.stats.top_grid, g.stats.top_resolution) = (stats, resolution);
    }
    // Every array is bound or addressed, so none may be empty.
    if g.cells.is_empty() {
        g.cells.push([0; 2]);
    }
    if g.references.is_empty() {
        g.references.push(0);
    }
    if g.nodes.is_empty() {
        g.nodes.push([0; 4]);
    }
    if g.positions.is_empty() {
        g.positions.push([0.0; 4]);
        g.normals.push([0.0; 4]);
        g.triangles.push([0; 4]);
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A candidate costs four triangle tests, and each kind of the scene adds its code: one
    /// for a sphere or a box, none for planes (tested apart), four for the torus, eight for a
    /// CSG; the kinds sum.
    #[test]
    fn object_test_costs_sum_the_scenes_kinds() {
        use crate::gpu::{OBJECT_BOX, OBJECT_CSG, OBJECT_PLANE, OBJECT_SPHERE, OBJECT_TORUS};
        assert_eq!(object_test_cost(0), 4.0);
        assert_eq!(
            object_test_cost(1 << OBJECT_SPHERE | 1 << OBJECT_PLANE),
            5.0
        );
        assert_eq!(object_test_cost(1 << OBJECT_SPHERE | 1 << OBJECT_BOX), 6.0);
        assert_eq!(
            object_test_cost(1 << OBJECT_SPHERE | 1 << OBJECT_TORUS | 1 << OBJECT_CSG),
            17.0
        );
        // The flags above the kinds' bits do not count.
        assert_eq!(
            object_test_cost(1 << OBJECT_SPHERE | crate::gpu::SCENE_KINDS_TRANSFORMED),
            5.0
        );
    }

    /// Every mesh's triplets follow every mesh's vertices and hold each triangle's three
    /// positions, its index and its MTL slot: in reference order, each triangle once, where
    /// the kind references a triangle once; else in triangle order.
    /// A scene's one mesh instance is walked before the top level, whatever else the scene
    /// holds, and the top level is not walked where it holds nothing else: planes are tested
    /// apart and do not count; a second instance makes none the one.
    #[test]
    fn one_mesh_instance_and_a_top_level_of_it_alone() {
        use crate::gpu::SCENE_KINDS_ONE_MESH;
        let bunny = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/meshes/bunny.obj");
        let mesh = format!("[[objects]]\ntype = \"mesh\"\npath = \"{bunny}\"\n");
        let plane = "[[objects]]\ntype = \"plane\"\npoint = [0, -1, 0]\nnormal = [0, 1, 0]\n";
        let sphere = "[[objects]]\ntype = \"sphere\"\ncenter = [3, 0, 0]\nradius = 1\n";
        let camera = "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n";
        let cases = [
            (mesh.clone(), Some(0), true),
            (format!("{plane}{mesh}"), Some(1), true),
            (format!("{plane}{mesh}{plane}"), Some(1), true),
            (format!("{mesh}{mesh}"), None, false),
            (format!("{mesh}{sphere}"), Some(0), false),
            (format!("{sphere}{plane}{mesh}"), Some(2), false),
            (format!("{sphere}{mesh}{mesh}"), None, false),
            (sphere.to_string(), None, false),
            (format!("{plane}{sphere}"), None, false),
            (plane.to_string(), None, false),
        ];
        for (objects, one_mesh, alone) in cases {
            let text = format!("{camera}{objects}");
            let scene = Scene::from_toml(&text, std::path::Path::new("unit.toml")).unwrap();
            for kind in AccelKind::ALL {
                let g = build(
                    &scene,
                    crate::accel::DEFAULT_DENSITY,
                    AccelChoice::both(kind),
                );
                assert_eq!(g.one_mesh(), one_mesh, "{kind:?}: {objects}");
                assert_eq!(g.top_is_one_mesh(), alone, "{kind:?}: {objects}");
                let bit = g.scene_kinds() & SCENE_KINDS_ONE_MESH != 0;
                assert_eq!(bit, one_mesh.is_some(), "{kind:?}: {objects}");
            }
        }
    }

    #[test]
    fn triplets_hold_each_triangle_in_the_walks_order() {
        let bunny = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/meshes/bunny.obj");
        let text = format!(
            "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n[[objects]]\ntype = \"mesh\"\npath = \"{bunny}\"\n"
        );
        let mut scene = Scene::from_toml(&text, std::path::Path::new("unit.toml")).unwrap();
        // A second mesh, its triangles reversed, with three MTL slots.
        let mut other = (*scene.meshes[0]).clone();
        other.triangles.reverse();
        other.triangle_materials = (0..other.triangles.len() as u32).map(|i| i % 3).collect();
        other.materials = vec![Default::default(); 3];
        scene.meshes.push(std::sync::Arc::new(other));
        let vertices: usize = scene.meshes.iter().map(|m| m.positions.len()).sum();
        for kind in AccelKind::ALL {
            let g = build(
                &scene,
                crate::accel::DEFAULT_DENSITY,
                AccelChoice::both(kind),
            );
            let mut next = vertices;
            for (mesh, m) in scene.meshes.iter().zip(&g.meshes) {
                assert_eq!(m.triplet_base as usize, next, "{kind:?}");
                let n = mesh.triangles.len();
                let order: Vec<u32> = if kind.references_once() {
                    let first = m.tree.nodes[2] as usize;
                    let refs = &g.references[first..first + n];
                    let mut sorted = refs.to_vec();
                    sorted.sort_unstable();
                    assert!(sorted.iter().copied().eq(0..n as u32), "{kind:?}");
                    refs.to_vec()
                } else {
                    (0..n as u32).collect()
                };
                for (k, &tri) in order.iter().enumerate() {
                    let at = m.triplet_base as usize + 3 * k;
                    let v = &g.positions[at..at + 3];
                    for (c, &i) in mesh.triangles[tri as usize].iter().enumerate() {
                        assert_eq!(v[c][..3], mesh.positions[i as usize].to_array());
                    }
                    assert_eq!(v[0][3] as u32 * 4096 + v[1][3] as u32, tri, "{kind:?}");
                    let slot = mesh
                        .triangle_materials
                        .get(tri as usize)
                        .copied()
                        .unwrap_or(0);
                    assert_eq!(v[2][3], slot as f32);
                }
                next += 3 * n;
            }
            assert_eq!(g.positions.len(), next, "{kind:?}");
        }
    }

    #[test]
    fn trees_beyond_the_walks_packed_indices_are_refused() {
        let mut g = SceneGeometry {
            accels: AccelChoice::both(AccelKind::Bvh),
            ..Default::default()
        };
        assert_eq!(g.tree_limit_error(Vec3::ZERO), None);
        let limit = crate::accel::bvh::MAX_PACKED_INDEX as u32;
        g.meshes.push(GpuMesh::default());
        g.meshes[0].tree.nodes = [0, limit, 0, 1];
        let msg = g.tree_limit_error(Vec3::ZERO).expect("too many nodes");
        assert!(
            msg.starts_with("the BVH of mesh 0 has 536870912 nodes, above the BVH walk's limit"),
            "{msg}"
        );
        // A leaf whose references end past the limit.
        g.meshes[0].tree.nodes = [0, 1, 0, 0];
        let leaf = BvhNode {
            left_or_first: limit - 2,
            count: 3,
            ..Default::default()
        };
        g.nodes = bytemuck::cast_slice(&[leaf]).to_vec();
        let msg = g
            .tree_limit_error(Vec3::ZERO)
            .expect("references past the limit");
        assert!(msg.contains("536870913 references"), "{msg}");
        g.nodes = bytemuck::cast_slice(&[BvhNode { count: 2, ..leaf }]).to_vec();
        assert_eq!(g.tree_limit_error(Vec3::ZERO), None);
    }

    #[test]
    fn coordinates_beyond_the_wide_walks_reach_are_refused() {
        for kind in [AccelKind::Bvh4, AccelKind::Bvh8] {
            let mut g = SceneGeometry {
                accels: AccelChoice::both(kind),
                ..Default::default()
            };
            g.top_tree.nodes = [0, 1, 0, 0];
            g.top_tree.max = [1.0, 2e18, 0.0, 0.0];
            let msg = g.tree_limit_error(Vec3::ZERO).expect("a box too far out");
            assert!(
                msg.contains("within ±1e18, and the scene reaches 2e18"),
                "{kind:?}: {msg}"
            );
            g.top_tree.max = [1.0, 1e17, 0.0, 0.0];
            assert_eq!(g.tree_limit_error(Vec3::ZERO), None);
            // The eye, for the top level; a mesh's box in its own space.
            assert!(g.tree_limit_error(Vec3::new(0.0, 0.0, -3e18)).is_some());
            g.meshes.push(GpuMesh::default());
            g.meshes[0].tree.min = [-5e18, 0.0, 0.0, 0.0];
            assert!(g.tree_limit_error(Vec3::ZERO).is_some());
            // The binary BVH takes any finite coordinate.
            g.accels = AccelChoice::both(AccelKind::Bvh);
            assert_eq!(g.tree_limit_error(Vec3::new(0.0, 0.0, -3e18)), None);
        }
    }
}
