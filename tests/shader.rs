//! The WGSL program without a GPU: naga parses and validates the composed source, and its
//! reflection of `struct Params` must match the Rust struct the host uploads, field by field.

use swarmplc::engine::gpu::shader::{self, Params, Shape};
use swarmplc::model::scheme::Scheme;

fn module(shape: Shape) -> naga::Module {
    let source = shader::source(shape);
    naga::front::wgsl::parse_str(&source).unwrap_or_else(|e| panic!("{shape:?}: {}", e.emit_to_string(&source)))
}

/// Every scheme's program, for a small and a large swarm and one trial or several per workgroup.
#[test]
fn the_shader_source_is_valid_wgsl() {
    for scheme in Scheme::ALL {
        for (robots, trials_per_group) in [(3, 1), (10, 8), (1024, 1)] {
            let shape = Shape { robots, trials_per_group, scheme };
            let m = module(shape);
            naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
                .validate(&m)
                .unwrap_or_else(|e| panic!("{shape:?}: {}", e.emit_to_string(&shader::source(shape))));
            for entry in ["swarm", "philox_probe", "conceal_probe"] {
                assert!(m.entry_points.iter().any(|e| e.name == entry), "entry point {entry}");
            }
        }
    }
}

#[test]
fn params_has_the_same_layout_in_rust_and_wgsl() {
    let m = module(Shape { robots: 10, trials_per_group: 8, scheme: Scheme::Eef });
    let (_, ty) =
        m.types.iter().find(|(_, t)| t.name.as_deref() == Some("Params")).expect("struct Params in the shaders");
    let naga::TypeInner::Struct { members, span } = &ty.inner else { panic!("Params is not a struct") };
    assert_eq!(*span as usize, std::mem::size_of::<Params>(), "struct size");
    let rust = Params::fields();
    assert_eq!(members.len(), rust.len(), "field count");
    let layouter = {
        let mut l = naga::proc::Layouter::default();
        l.update(m.to_ctx()).unwrap();
        l
    };
    for (w, (name, offset, size)) in members.iter().zip(rust) {
        assert_eq!(w.name.as_deref(), Some(name), "field order");
        assert_eq!(w.offset as usize, offset, "offset of {name}");
        assert_eq!(layouter[w.ty].size as usize, size, "size of {name}");
    }
}

/// Every storage buffer of the WGSL has the binding and access `shader::BINDINGS` declares
/// (the host's layout and bind groups read that list), and every declared binding exists.
#[test]
fn the_bindings_are_the_shaders() {
    let m = module(Shape { robots: 10, trials_per_group: 8, scheme: Scheme::Eef });
    let mut seen = Vec::new();
    for (_, var) in m.global_variables.iter() {
        let (Some(b), naga::AddressSpace::Storage { access }) = (&var.binding, var.space) else { continue };
        let name = var.name.clone().unwrap_or_default();
        let declared =
            shader::BINDINGS.iter().find(|d| d.var == name).unwrap_or_else(|| panic!("{name} is not declared"));
        assert_eq!((b.group, b.binding), (0, declared.index), "{name}'s binding");
        assert_eq!(!access.contains(naga::StorageAccess::STORE), declared.read_only, "{name}'s access");
        seen.push(name);
    }
    for d in shader::BINDINGS {
        assert!(seen.iter().any(|s| s == d.var), "{} is declared but not in the shaders", d.var);
    }
}
