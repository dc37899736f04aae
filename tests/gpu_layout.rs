//! Every GPU struct's size and field offsets in Rust match what the compiled kernels expect,
//! read from the SPIR-V itself (OpMemberDecorate Offset, OpDecorate ArrayStride).

use std::collections::HashMap;
use std::mem::{offset_of, size_of};

use luch::gpu::{self, kernels::LAYOUT_SPIRV};

/// What the SPIR-V says about one struct type.
#[derive(Debug, Default, Clone)]
struct SpirvStruct {
    members: Vec<(String, u32)>,
    array_stride: Option<u32>,
}

/// Struct name → layouts found (one per module that declares it).
fn structs_in(words: &[u32]) -> Vec<(String, SpirvStruct)> {
    let mut names: HashMap<u32, String> = HashMap::new();
    let mut member_names: HashMap<(u32, u32), String> = HashMap::new();
    let mut offsets: HashMap<(u32, u32), u32> = HashMap::new();
    let mut strides: HashMap<u32, u32> = HashMap::new();
    let mut structs: Vec<(u32, usize)> = Vec::new();
    let mut array_of: HashMap<u32, u32> = HashMap::new();
    let string = |ws: &[u32]| -> String {
        let bytes: Vec<u8> = ws
            .iter()
            .flat_map(|w| w.to_le_bytes())
            .take_while(|&b| b != 0)
            .collect();
        String::from_utf8(bytes).unwrap()
    };
    let mut i = 5;
    while i < words.len() {
        let count = (words[i] >> 16) as usize;
        let op = words[i] & 0xffff;
        let w = &words[i..i + count];
        match op {
            5 => {
                names.insert(w[1], string(&w[2..]));
            }
            6 => {
                member_names.insert((w[1], w[2]), string(&w[3..]));
            }
            71 if w[2] == 6 => {
                strides.insert(w[1], w[3]);
            }
            72 if w[3] == 35 => {
                offsets.insert((w[1], w[2]), w[4]);
            }
            28 | 29 => {
                array_of.insert(w[1], w[2]);
            }
            30 => structs.push((w[1], count - 2)),
            _ => {}
        }
        i += count.max(1);
    }
    structs
        .into_iter()
        .filter_map(|(id, n)| {
            let name = names.get(&id)?.clone();
            let members = (0..n as u32)
                .map(|m| {
                    (
                        member_names.get(&(id, m)).cloned().unwrap_or_default(),
                        offsets.get(&(id, m)).copied().unwrap_or(u32::MAX),
                    )
                })
                .collect();
            let array_stride = array_of
                .iter()
                .find(|(_, &elem)| elem == id)
                .and_then(|(arr, _)| strides.get(arr).copied());
            let s = SpirvStruct {
                members,
                array_stride,
            };
            // glslang also declares an undecorated copy for function-local values: skip it.
            s.members
                .iter()
                .any(|(_, o)| *o != u32::MAX)
                .then_some((name, s))
        })
        .collect()
}

fn all_structs() -> HashMap<String, Vec<SpirvStruct>> {
    let mut all: HashMap<String, Vec<SpirvStruct>> = HashMap::new();
    for (_, bytes) in LAYOUT_SPIRV {
        let words: Vec<u32> = bytes
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        assert_eq!(words[0], 0x0723_0203, "SPIR-V magic");
        for (name, s) in structs_in(&words) {
            all.entry(name).or_default().push(s);
        }
    }
    all
}

macro_rules! check_struct {
    ($all:expr, $ty:ident { $($field:ident),* $(,)? }) => {{
        let expected: Vec<(String, u32)> = vec![$((stringify!($field).to_string(), offset_of!(gpu::$ty, $field) as u32)),*];
        let found = $all.get(stringify!($ty)).unwrap_or_else(|| panic!("{} is in no compiled kernel", stringify!($ty)));
        for s in found {
            assert_eq!(s.members, expected, "{}: member names/offsets differ between GLSL and Rust", stringify!($ty));
            if let Some(stride) = s.array_stride {
                assert_eq!(stride as usize, size_of::<gpu::$ty>(), "{}: array stride vs size_of", stringify!($ty));
            }
        }
        found.len()
    }};
}

#[test]
fn gpu_structs_match_compiled_kernels() {
    let all = all_structs();
    let mut strided = 0;
    check_struct!(
        all,
        FrameParams {
            camera_origin,
            camera_forward,
            camera_right,
            camera_up,
            background,
            ambient,
            width,
            height,
            object_count,
            light_count,
            max_depth,
            shadow_mode,
            ray_capacity,
            shadow_capacity,
            min_contribution,
            output_encoding,
            pixel_count,
            plane_count,
            top_grid,
            top_tree,
            positions_normals_address,
            triangles_cells_address,
            references_nodes_address,
            sampling,
            lens_filter,
            shutter,
            effects,
            fog,
            fog_height,
            one_mesh,
        }
    );
    // FrameParams is a uniform block member, never an array: its size is its last member's
    // end (a uvec4).
    let frame = &all["FrameParams"][0];
    assert_eq!(
        frame.members.last().unwrap().1 as usize + 16,
        size_of::<gpu::FrameParams>()
    );
    check_struct!(
        all,
        GpuGrid {
            min,
            max,
            cell_size,
            resolution,
            reference_base
        }
    );
    check_struct!(all, GpuTree { min, max, nodes });
    check_struct!(
        all,
        GpuMesh {
            grid,
            tree,
            vertex_base,
            triangle_base,
            material_base,
            has_normals,
            triplet_base,
            pad0,
            pad1,
            pad2
        }
    );
    check_struct!(
        all,
        GpuInstance {
            world_to_object,
            normal_to_world,
            mesh,
            object,
            use_mesh_materials,
            motion
        }
    );
    check_struct!(
        all,
        GpuObject {
            a,
            b,
            c,
            d,
            kind,
            material,
            instance,
            program
        }
    );
    check_struct!(
        all,
        GpuMaterial {
            color_ambient,
            specular_color_diffuse,
            transmission_color_specular,
            checker_color_size,
            shininess_kr_kt_ior,
            roughness,
        }
    );
    check_struct!(
        all,
        GpuLight {
            position,
            intensity,
            attenuation,
            axis_u,
            axis_v,
            shape,
            samples,
            strata_x,
            strata_y
        }
    );
    check_struct!(
        all,
        RayItem {
            origin,
            pixel,
            direction,
            depth,
            weight,
            tmax
        }
    );
    check_struct!(
        all,
        HitItem {
            t,
            object,
            primitive,
            u,
            v,
            pad0
        }
    );
    check_struct!(
        all,
        ShadowRay {
            origin,
            pixel,
            to_light,
            pad0,
            contribution,
            pad1
        }
    );
    check_struct!(
        all,
        QueueCounters {
            ray_count,
            shadow_count,
            pad0,
            ray_dispatch,
            shadow_dispatch
        }
    );
    check_struct!(
        all,
        BounceStats {
            rays,
            hits,
            misses,
            spawned,
            cut_depth,
            cut_contribution,
            dropped,
            shadow_rays,
            shadow_unoccluded,
            shadow_dropped,
            kind_tests
        }
    );
    check_struct!(
        all,
        AovPixel {
            cells,
            tests,
            rays,
            shadow_rays,
            intervals,
            pad0,
            pad1,
            pad2,
            normal_depth,
            albedo
        }
    );
    check_struct!(
        all,
        PushConstants {
            bounce,
            wave_slot,
            first_pixel,
            pixel_count,
            sample_index,
            tile_x0,
            tile_y0,
            tile_stride,
            tile_width,
            apron,
            tile_height,
            pad0
        }
    );
    for name in [
        "GpuObject",
        "GpuMaterial",
        "GpuLight",
        "RayItem",
        "HitItem",
        "ShadowRay",
        "BounceStats",
        "GpuMesh",
        "GpuInstance",
        "AovPixel",
    ] {
        if all[name].iter().any(|s| s.array_stride.is_some()) {
            strided += 1;
        }
    }
    assert_eq!(
        strided, 10,
        "every array-of-struct binding checked for its stride"
    );
}
