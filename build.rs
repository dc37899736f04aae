//! Compiles every kernel under glsl/ to SPIR-V (Vulkan 1.2) with shaderc. `#include`s resolve
//! from glsl/common/, the constants of src/gpu/constants.rs arrive as macros, and a GLSL error
//! fails the build with file:line.

use std::path::{Path, PathBuf};

#[allow(dead_code)]
mod constants {
    include!("src/gpu/constants.rs");
}

fn main() {
    let root =
        PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let glsl = root.join("glsl");
    let common = glsl.join("common");
    println!("cargo:rerun-if-changed=src/gpu/constants.rs");
    println!("cargo:rerun-if-changed=glsl");
    for entry in std::fs::read_dir(&common).expect("glsl/common exists") {
        let path = entry.expect("readable glsl/common").path();
        println!("cargo:rerun-if-changed={}", path.display());
    }

    let compiler = shaderc::Compiler::new().expect("shaderc compiler");
    let mut failed = Vec::new();
    let mut embedded = String::new();
    let mut embedded_layout = String::new();
    for (stage, suffix, variant) in constants::KERNEL_BUILDS {
        let source_path = glsl.join(format!("{stage}.comp"));
        println!("cargo:rerun-if-changed={}", source_path.display());
        let source = std::fs::read_to_string(&source_path)
            .unwrap_or_else(|e| panic!("{}: {e}", source_path.display()));
        let mut options = shaderc::CompileOptions::new().expect("shaderc options");
        options.set_target_env(
            shaderc::TargetEnv::Vulkan,
            shaderc::EnvVersion::Vulkan1_2 as u32,
        );
        options.set_target_spirv(shaderc::SpirvVersion::V1_5);
        options.set_source_language(shaderc::SourceLanguage::GLSL);
        options.set_warnings_as_errors();
        for (name, value) in constants::SHADER_DEFINES {
            options.add_macro_definition(name, Some(&value.to_string()));
        }
        for (name, value) in constants::SHADER_FLOAT_DEFINES {
            // `{:e}` writes the shortest digits that read back as the same f32 (3e38).
            options.add_macro_definition(name, Some(&format!("{value:e}")));
        }
        for (name, value) in *variant {
            options.add_macro_definition(name, Some(value));
        }
        let include_root = common.clone();
        options.set_include_callback(move |name, _kind, _from, _depth| {
            let path = include_root.join(name);
            let content =
                std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
            Ok(shaderc::ResolvedInclude {
                resolved_name: path.display().to_string(),
                content,
            })
        });
        let display = Path::new("glsl").join(format!("{stage}.comp"));
        // The optimised module runs; the unoptimised one keeps the struct and member names that
        // tests/gpu_layout.rs reads to check every offset against the Rust structs.
        for (level, ext, list) in [
            (
                shaderc::OptimizationLevel::Performance,
                "spv",
                &mut embedded,
            ),
            (
                shaderc::OptimizationLevel::Zero,
                "layout.spv",
                &mut embedded_layout,
            ),
        ] {
            options.set_optimization_level(level);
            match compiler.compile_into_spirv(
                &source,
                shaderc::ShaderKind::Compute,
                &display.display().to_string(),
                "main",
                Some(&options),
            ) {
                Ok(artifact) => {
                    let name = format!("{stage}{suffix}.{ext}");
                    std::fs::write(out.join(&name), artifact.as_binary_u8())
                        .unwrap_or_else(|e| panic!("{name}: {e}"));
                    list.push_str(&format!(
                        "(\"{stage}{suffix}\", include_bytes!(concat!(env!(\"OUT_DIR\"), \"/{name}\"))),\n"
                    ));
                }
                Err(e) => {
                    failed.push(e.to_string());
                    break;
                }
            }
        }
    }
    if !failed.is_empty() {
        for message in &failed {
            for line in message.lines() {
                println!("cargo:warning={line}");
            }
        }
        eprintln!("{}", failed.join("\n"));
        std::process::exit(1);
    }
    std::fs::write(
        out.join("kernels.rs"),
        format!(
            "/// Every compiled kernel: (SPIR-V name without `.spv`, optimised bytes).\n\
             pub static SPIRV: &[(&str, &[u8])] = &[\n{embedded}];\n\
             /// The same kernels unoptimised, with debug names, for layout checks.\n\
             pub static LAYOUT_SPIRV: &[(&str, &[u8])] = &[\n{embedded_layout}];\n"
        ),
    )
    .expect("write kernels.rs");
}
