//! Writes the project's own mannequin and its motions (`assets/mannequin/`), and the second
//! rig that motions are retargeted onto (`assets/second_rig/`).
//!
//! `cargo run --example make_mannequin` from the repository root. The output is
//! deterministic; `tests/mannequin.rs` checks that the committed files match it.

mod mannequin;

fn main() -> std::io::Result<()> {
    for (path, text) in mannequin::files() {
        if let Some(dir) = std::path::Path::new(path).parent() {
            std::fs::create_dir_all(dir)?;
        }
        std::fs::write(path, &text)?;
        println!("wrote {path} ({} bytes)", text.len());
    }
    for (path, glb) in [(mannequin::GLB, mannequin::glb()), (mannequin::second_rig::GLB, mannequin::second_rig::glb())]
    {
        if let Some(dir) = std::path::Path::new(path).parent() {
            std::fs::create_dir_all(dir)?;
        }
        std::fs::write(path, &glb)?;
        println!("wrote {path} ({} bytes)", glb.len());
    }
    Ok(())
}
