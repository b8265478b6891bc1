//! Writes the project's own mannequin and its motions (`assets/mannequin/`).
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
    let glb = mannequin::glb();
    std::fs::write(mannequin::GLB, &glb)?;
    println!("wrote {} ({} bytes)", mannequin::GLB, glb.len());
    Ok(())
}
