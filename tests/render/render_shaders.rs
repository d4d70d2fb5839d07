//! Every shader in `shaders/` parses and validates with naga (the version wgpu 30 uses),
//! with no GPU; and the renderer embeds exactly the file on disk.

use std::path::Path;

fn validate(path: &Path) -> naga::Module {
    let source = std::fs::read_to_string(path).unwrap();
    let module = naga::front::wgsl::parse_str(&source).unwrap_or_else(|e| {
        panic!(
            "{}",
            e.emit_to_string_with_path(&source, &path.display().to_string())
        )
    });
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&source)));
    module
}

#[test]
fn every_shader_parses_and_validates() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut count = 0;
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "wgsl"))
        .collect();
    entries.sort();
    for path in entries {
        let module = validate(&path);
        assert!(
            !module.entry_points.is_empty(),
            "{} has no entry point",
            path.display()
        );
        count += 1;
    }
    assert!(count > 0, "no .wgsl files in {}", dir.display());
}

#[test]
fn embedded_shaders_are_the_files_and_have_the_entry_points_the_pipelines_name() {
    for (file, embedded) in [
        ("scene.wgsl", slider_twin::render::SCENE_WGSL),
        ("text.wgsl", slider_twin::render::TEXT_WGSL),
        ("composite.wgsl", slider_twin::render::COMPOSITE_WGSL),
    ] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("shaders")
            .join(file);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), embedded, "{file}");
        let module = validate(&path);
        let names: Vec<(&str, naga::ShaderStage)> = module
            .entry_points
            .iter()
            .map(|e| (e.name.as_str(), e.stage))
            .collect();
        assert!(
            names.contains(&("vs_main", naga::ShaderStage::Vertex)),
            "{file}: {names:?}"
        );
        assert!(
            names.contains(&("fs_main", naga::ShaderStage::Fragment)),
            "{file}: {names:?}"
        );
    }
}
