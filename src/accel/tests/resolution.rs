//! The Cleary & Wyvill resolution rule, flat scenes and the caps.

use glam::Vec3;

use super::builder::{check_layout, check_references};
use super::scenes::{soup, Mesh, Rng};
use crate::accel::grid::resolution;
use crate::accel::{Boxes, Grid, MAX_CELLS, MAX_CELLS_PER_AXIS};

#[test]
fn cube_gets_cube_root_cells_per_axis() {
    let n = 4000;
    let mesh = soup(21, n, 0.01);
    for density in [1.0f32, 2.0, 4.0, 8.0] {
        let (grid, _) = Grid::build(&mesh.prims(), density);
        let expected = (f64::from(density) * n as f64).cbrt();
        for r in grid.resolution {
            assert!(
                (f64::from(r) - expected).abs() <= 1.0,
                "{:?} vs {expected}",
                grid.resolution
            );
        }
    }
}

#[test]
fn flat_scene_gets_square_root_cells_and_one_layer() {
    let mut rng = Rng::seeded(4);
    let mut mesh = Mesh::default();
    for _ in 0..3000 {
        let c = rng.in_box(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0));
        let mut v = || c + rng.in_box(Vec3::new(-0.01, -0.01, 0.0), Vec3::new(0.01, 0.01, 0.0));
        mesh.push([v(), v(), v()]);
    }
    let (grid, stats) = Grid::build(&mesh.prims(), 2.0);
    let expected = (2.0f64 * 3000.0).sqrt();
    assert_eq!(grid.resolution[2], 1);
    for r in &grid.resolution[..2] {
        assert!(
            (f64::from(*r) - expected).abs() <= 1.0,
            "{:?}",
            grid.resolution
        );
    }
    assert!(grid.cell_size.is_finite() && grid.cell_size.cmpgt(Vec3::ZERO).all());
    assert_eq!(stats.skipped, 0);
    check_layout(&grid, mesh.triangles.len());
    check_references(&grid, &mesh);
}

#[test]
fn line_of_flat_boxes_gets_one_row() {
    let boxes: Vec<(Vec3, Vec3)> = (0..100)
        .map(|i| {
            (
                Vec3::new(i as f32, 2.0, 3.0),
                Vec3::new(i as f32 + 0.5, 2.0, 3.0),
            )
        })
        .collect();
    let (grid, stats) = Grid::build(&Boxes { boxes: &boxes }, 2.0);
    assert_eq!(grid.resolution, [200, 1, 1]);
    // Each box is half a unit long and the cells about as long: one or two cells per box.
    assert!(
        (100..=200).contains(&stats.references),
        "{}",
        stats.references
    );
    check_layout(&grid, 100);
}

#[test]
fn resolution_rule_edge_cases() {
    assert_eq!(resolution(Vec3::ZERO, 1000, 2.0), [1, 1, 1]);
    assert_eq!(resolution(Vec3::ONE, 0, 2.0), [1, 1, 1]);
    assert_eq!(resolution(Vec3::new(1.0, 0.0, 0.0), 10, 2.0), [20, 1, 1]);
    assert_eq!(resolution(Vec3::new(1.0, 1e-9, 0.0), 8, 2.0), [16, 1, 1]);
    assert_eq!(resolution(Vec3::new(4.0, 1.0, 0.0), 4, 1.0), [4, 1, 1]);
    assert_eq!(
        resolution(Vec3::new(1.0, 1.0, 1.0), 1000, 1.0),
        [10, 10, 10]
    );
    let huge = resolution(Vec3::ONE, usize::MAX, 1e9);
    assert!(huge.iter().map(|&r| u64::from(r)).product::<u64>() <= u64::from(MAX_CELLS));
    let long = resolution(Vec3::new(1.0, 1e-3, 1e-3), 1_000_000, 8.0);
    assert_eq!(long[0], MAX_CELLS_PER_AXIS);
    let (grid, _) = Grid::build(&soup(1, 10, 0.1).prims(), 0.0);
    check_layout(&grid, 10);
}
