//! Builder properties: layout invariants, conservative and tight references, determinism across
//! runs and thread counts, triangles on cell faces, skipped primitives.

use glam::{DVec3, Vec3};

use super::scenes::{all_cells, bunny, cell_box, clip_overlap, soup, Mesh, Rng};
use crate::accel::{Boxes, Grid, Primitives, Spheres};

/// `cells` has one entry per cell and its ranges partition `references` in order; references
/// ascend strictly within a cell and name primitives `< n`.
pub fn check_layout(grid: &Grid, n: usize) {
    let cells: usize = grid.resolution.iter().map(|&r| r as usize).product();
    assert!(grid.resolution.iter().all(|&r| r >= 1));
    assert_eq!(grid.cells.len(), cells);
    let mut next = 0u32;
    for &[first, count] in &grid.cells {
        assert_eq!(first, next, "cell ranges must be contiguous and in order");
        next += count;
        let refs = &grid.references[first as usize..(first + count) as usize];
        assert!(
            refs.windows(2).all(|w| w[0] < w[1]),
            "references must ascend within a cell"
        );
        assert!(refs.iter().all(|&r| (r as usize) < n));
    }
    assert_eq!(next as usize, grid.references.len());
    let expected = (grid.max - grid.min) / Vec3::from_array(grid.resolution.map(|r| r as f32));
    assert_eq!(grid.cell_size, expected);
}

/// For each triangle with bounds, against every cell of its bounds' range (one cell wider):
/// a cell it meets (clipping oracle) references it; a cell that references it meets it once
/// enlarged by twice the margin; no cell outside its margin-enlarged bounds references it; and
/// the cell holding each of a dense set of points on the triangle references it.
pub fn check_references(grid: &Grid, mesh: &Mesh) {
    let prims = mesh.prims();
    let margin = grid.margin().as_dvec3();
    let mut cells_of = vec![Vec::new(); mesh.triangles.len()];
    for (index, _) in grid.cells.iter().enumerate() {
        for &prim in grid.cell_references(index) {
            cells_of[prim as usize].push(index);
        }
    }
    let (min, size) = (grid.min.as_dvec3(), grid.cell_size.as_dvec3());
    let res = grid.resolution.map(|r| r as i64);
    let cell_of = |p: DVec3| {
        let c = ((p - min) / size).floor();
        [0, 1, 2].map(|a| (c[a] as i64).clamp(0, res[a] - 1) as u32)
    };
    for (i, cells) in cells_of.iter().enumerate() {
        let Some((lo, hi)) = prims.bounds(i) else {
            assert!(cells.is_empty(), "skipped triangle {i} is referenced");
            continue;
        };
        let v = mesh.vertices(i);
        let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
        let (c0, c1) = (cell_of(lo - size), cell_of(hi + size));
        for z in c0[2]..=c1[2] {
            for y in c0[1]..=c1[1] {
                for x in c0[0]..=c1[0] {
                    let index = grid.cell_index([x, y, z]);
                    let referenced = cells.contains(&index);
                    let (b_lo, b_hi) = cell_box(grid, [x, y, z]);
                    if clip_overlap(v, b_lo, b_hi) {
                        assert!(
                            referenced,
                            "triangle {i} meets cell {:?} but is missing",
                            [x, y, z]
                        );
                    }
                    if referenced {
                        let loose = clip_overlap(v, b_lo - 2.0 * margin, b_hi + 2.0 * margin);
                        assert!(
                            loose,
                            "triangle {i} referenced by distant cell {:?}",
                            [x, y, z]
                        );
                        let near = b_lo.cmple(hi + margin).all() && lo.cmple(b_hi + margin).all();
                        assert!(near, "triangle {i} referenced outside its bounds");
                    }
                }
            }
        }
        assert!(cells.iter().all(|&c| {
            let [x, y, z] = [
                c % res[0] as usize,
                c / res[0] as usize % res[1] as usize,
                c / (res[0] * res[1]) as usize,
            ]
            .map(|k| k as u32);
            (c0[0]..=c1[0]).contains(&x)
                && (c0[1]..=c1[1]).contains(&y)
                && (c0[2]..=c1[2]).contains(&z)
        }));
        let [v0, v1, v2] = v.map(|p| p.as_dvec3());
        const STEPS: u32 = 24;
        for s in 0..=STEPS {
            for t in 0..=STEPS - s {
                let (u, w) = (
                    f64::from(s) / f64::from(STEPS),
                    f64::from(t) / f64::from(STEPS),
                );
                let p = v0 + (v1 - v0) * u + (v2 - v0) * w;
                let index = grid.cell_index(cell_of(p));
                assert!(
                    cells.contains(&index),
                    "point {p} of triangle {i} not referenced"
                );
            }
        }
    }
}

#[test]
fn random_soups_are_referenced_exactly() {
    for (seed, n, size, density) in [
        (1, 300, 0.05, 2.0),
        (2, 2000, 0.02, 4.0),
        (3, 200, 0.3, 8.0),
    ] {
        let mesh = soup(seed, n, size);
        let (grid, stats) = Grid::build(&mesh.prims(), density);
        check_layout(&grid, n);
        check_references(&grid, &mesh);
        assert_eq!(stats.references, grid.references.len());
        assert_eq!(stats.skipped, 0);
        assert_eq!(
            stats.empty_cells,
            grid.cells.iter().filter(|c| c[1] == 0).count()
        );
        assert_eq!(
            stats.bytes,
            grid.cells.len() * 8 + grid.references.len() * 4
        );
    }
}

#[test]
fn bunny_is_referenced_exactly() {
    let Some(mesh) = bunny() else { return };
    assert_eq!(mesh.triangles.len(), 3674);
    for density in [1.0, 2.0, 4.0, 8.0] {
        let (grid, stats) = Grid::build(&mesh.prims(), density);
        check_layout(&grid, mesh.triangles.len());
        check_references(&grid, &mesh);
        let (again, _) = Grid::build_with_threads(&mesh.prims(), density, 1);
        assert!(grid == again, "bunny build differs between thread counts");
        eprintln!(
            "bunny λ={density}: {:?}, {:.2} refs/triangle, {} empty of {} cells, {:.3} ms",
            grid.resolution,
            stats.references as f64 / 3674.0,
            stats.empty_cells,
            grid.cells.len(),
            stats.build_seconds * 1e3
        );
    }
}

#[test]
fn builds_are_identical_across_runs_and_threads() {
    let mesh = soup(7, 6000, 0.04);
    let (reference, _) = Grid::build_with_threads(&mesh.prims(), 3.0, 1);
    for threads in [1, 2, 3, 5, 8] {
        for _ in 0..2 {
            let (grid, _) = Grid::build_with_threads(&mesh.prims(), 3.0, threads);
            assert!(grid == reference, "build with {threads} threads differs");
        }
    }
    let (grid, _) = Grid::build(&mesh.prims(), 3.0);
    assert!(grid == reference);
}

/// Triangles lying exactly in cell faces, along cell edges and through cell corners are
/// referenced by the cells on every side. The frame triangle fixes the grid box; filler triangles
/// keep the primitive count, hence the resolution, the same when the face triangles replace some.
#[test]
fn triangles_on_cell_faces_reach_both_cells() {
    let frame = [
        Vec3::ZERO,
        Vec3::new(4.0, 4.0, 0.0),
        Vec3::new(0.0, 4.0, 4.0),
    ];
    let fillers = soup(11, 64, 0.01);
    let mut mesh = Mesh::default();
    mesh.push(frame);
    for i in 0..64 {
        mesh.push(fillers.vertices(i).map(|p| p * 3.2 + Vec3::splat(0.4)));
    }
    let (grid, _) = Grid::build(&mesh.prims(), 1.0);
    let boundary = |a: usize, i: u32| grid.min[a] + i as f32 * grid.cell_size[a];
    let [nx, ny, nz] = grid.resolution;
    assert!(nx >= 3 && ny >= 3 && nz >= 3, "{:?}", grid.resolution);

    let (x1, y1, z1) = (boundary(0, 1), boundary(1, 1), boundary(2, 1));
    let (x2, y2, z2) = (boundary(0, 2), boundary(1, 2), boundary(2, 2));
    let on_face = [
        // In the plane x = x1, inside the cells y, z = 1.
        [
            Vec3::new(x1, y1 + 0.1, z1 + 0.1),
            Vec3::new(x1, y2 - 0.1, z1 + 0.1),
            Vec3::new(x1, y1 + 0.1, z2 - 0.1),
        ],
        // Along the cell edge x = x1, y = y1.
        [
            Vec3::new(x1, y1, z1 + 0.1),
            Vec3::new(x1, y1, z2 - 0.1),
            Vec3::new(x1 - 0.1, y1 - 0.1, z1 + 0.2),
        ],
        // Touching the corner (x2, y2, z2) with one vertex.
        [
            Vec3::new(x2, y2, z2),
            Vec3::new(x2 - 0.2, y2 - 0.1, z2 - 0.1),
            Vec3::new(x2 - 0.1, y2 - 0.2, z2 - 0.1),
        ],
    ];
    let mut with_faces = mesh.clone();
    with_faces
        .triangles
        .truncate(with_faces.triangles.len() - on_face.len());
    for tri in on_face {
        with_faces.push(tri);
    }
    let (faces_grid, _) = Grid::build(&with_faces.prims(), 1.0);
    assert_eq!(
        (faces_grid.min, faces_grid.max, faces_grid.resolution),
        (grid.min, grid.max, grid.resolution)
    );
    check_references(&faces_grid, &with_faces);
    let first = with_faces.triangles.len() as u32 - 3;
    let refs = |c: [u32; 3]| {
        faces_grid
            .cell_references(faces_grid.cell_index(c))
            .to_vec()
    };
    for c in [[0, 1, 1], [1, 1, 1]] {
        assert!(refs(c).contains(&first), "face triangle missing from {c:?}");
    }
    for c in [[0, 0, 1], [1, 0, 1], [0, 1, 1], [1, 1, 1]] {
        assert!(
            refs(c).contains(&(first + 1)),
            "edge triangle missing from {c:?}"
        );
    }
    for c in [[1, 1, 1], [2, 2, 2], [2, 1, 1], [1, 2, 2]] {
        assert!(
            refs(c).contains(&(first + 2)),
            "corner triangle missing from {c:?}"
        );
    }
}

#[test]
fn degenerate_and_malformed_primitives_are_skipped() {
    let mut mesh = soup(5, 20, 0.1);
    let p = Vec3::new(0.5, 0.5, 0.5);
    mesh.push([p, p, p]); // zero area
    mesh.push([p, p + Vec3::X, p + 2.0 * Vec3::X]); // collinear
    mesh.push([p, Vec3::new(f32::NAN, 0.0, 0.0), Vec3::ONE]); // not finite
    mesh.triangles.push([0, 1, 1_000_000]); // index out of range
    let (grid, stats) = Grid::build(&mesh.prims(), 2.0);
    assert_eq!((stats.primitives, stats.skipped), (24, 4));
    check_layout(&grid, 24);
    check_references(&grid, &mesh);

    let empty = Mesh::default();
    let (grid, stats) = Grid::build(&empty.prims(), 2.0);
    assert_eq!(grid.resolution, [1, 1, 1]);
    assert_eq!((grid.cells.clone(), stats.references), (vec![[0, 0]], 0));
    assert!(grid.min.cmplt(grid.max).all());
    let (grid, _) = Grid::build(&mesh.prims(), f32::NAN);
    check_layout(&grid, 24);
}

/// Every sphere and box is referenced by the cell of each point sampled inside it, and only by
/// cells its bounds reach.
#[test]
fn spheres_and_boxes_are_referenced() {
    let mut rng = Rng::seeded(9);
    let spheres: Vec<(Vec3, f32)> = (0..500)
        .map(|_| (rng.in_box(Vec3::ZERO, Vec3::ONE), rng.range(0.005, 0.08)))
        .collect();
    let boxes: Vec<(Vec3, Vec3)> = spheres
        .iter()
        .map(|&(c, r)| (c - r, c + Vec3::new(r, 0.0, r)))
        .collect();
    let sphere_prims = Spheres { spheres: &spheres };
    let box_prims = Boxes { boxes: &boxes };
    let (sphere_grid, _) = Grid::build(&sphere_prims, 4.0);
    let (box_grid, _) = Grid::build(&box_prims, 4.0);
    check_layout(&sphere_grid, spheres.len());
    check_layout(&box_grid, boxes.len());
    for (grid, prims) in [
        (&sphere_grid, &sphere_prims as &dyn Sampled),
        (&box_grid, &box_prims),
    ] {
        let (min, size) = (grid.min.as_dvec3(), grid.cell_size.as_dvec3());
        for i in 0..prims.count() {
            for _ in 0..64 {
                let p = prims.sample(i, &mut rng);
                let c = ((p.as_dvec3() - min) / size).floor();
                let c =
                    [0, 1, 2].map(|a| (c[a] as i64).clamp(0, grid.resolution[a] as i64 - 1) as u32);
                let refs = grid.cell_references(grid.cell_index(c));
                assert!(
                    refs.contains(&(i as u32)),
                    "primitive {i} missing from cell {c:?}"
                );
            }
        }
        for c in all_cells(grid) {
            let (lo, hi) = cell_box(grid, c);
            let m = grid.margin().as_dvec3();
            for &i in grid.cell_references(grid.cell_index(c)) {
                let (b_lo, b_hi) = prims.bounds_of(i as usize);
                assert!((lo - m).cmple(b_hi).all() && b_lo.cmple(hi + m).all());
            }
        }
    }
}

/// Points inside primitives, for [`spheres_and_boxes_are_referenced`].
trait Sampled {
    fn count(&self) -> usize;
    fn sample(&self, i: usize, rng: &mut Rng) -> Vec3;
    fn bounds_of(&self, i: usize) -> (DVec3, DVec3);
}

impl Sampled for Spheres<'_> {
    fn count(&self) -> usize {
        self.spheres.len()
    }
    fn sample(&self, i: usize, rng: &mut Rng) -> Vec3 {
        let (c, r) = self.spheres[i];
        // On the surface, the part that reaches farthest into neighbouring cells.
        c + rng.direction() * r * 0.999_99
    }
    fn bounds_of(&self, i: usize) -> (DVec3, DVec3) {
        let (lo, hi) = self.bounds(i).unwrap();
        (lo.as_dvec3(), hi.as_dvec3())
    }
}

impl Sampled for Boxes<'_> {
    fn count(&self) -> usize {
        self.boxes.len()
    }
    fn sample(&self, i: usize, rng: &mut Rng) -> Vec3 {
        let (lo, hi) = self.boxes[i];
        let mut p = rng.in_box(lo, hi);
        // Snap one coordinate to a face: faces must be covered too.
        let a = rng.below(3);
        p[a] = if rng.unit() < 0.5 { lo[a] } else { hi[a] };
        p
    }
    fn bounds_of(&self, i: usize) -> (DVec3, DVec3) {
        let (lo, hi) = self.boxes[i];
        (lo.as_dvec3(), hi.as_dvec3())
    }
}
