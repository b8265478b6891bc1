//! Window test (main thread, so `harness = false`): runs the window examples in
//! screenshot mode and checks the PNG shows a real scene. Needs a display (CI uses xvfb-run).

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn example(name: &str) -> PathBuf {
    // target/<profile>/deps/screenshot-… → target/<profile>/examples/<name>
    let exe = std::env::current_exe().expect("test path");
    exe.parent().and_then(Path::parent).expect("target dir").join("examples").join(name)
}

fn distinct_colours(path: &Path) -> Result<usize, String> {
    let file = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(|e| e.to_string())?;
    let mut buf = vec![0; reader.output_buffer_size().ok_or("image too large")?];
    let info = reader.next_frame(&mut buf).map_err(|e| e.to_string())?;
    let channels = info.color_type.samples();
    Ok(buf[..info.buffer_size()].chunks(channels).map(|p| p[..3.min(p.len())].to_vec()).collect::<HashSet<_>>().len())
}

fn shot(name: &str) -> Result<String, String> {
    let out = std::env::temp_dir().join(format!("bevy_acclaim_ik_{name}_{}.png", std::process::id()));
    let _ = std::fs::remove_file(&out);
    let bin = example(name);
    let mut child = Command::new(&bin)
        .args(["--screenshot", out.to_str().unwrap(), "--frames", "60"])
        .env("BEVY_ASSET_ROOT", env!("CARGO_MANIFEST_DIR"))
        .spawn()
        .map_err(|e| format!("{}: {e} (build the examples with --features render)", bin.display()))?;
    let deadline = Instant::now() + Duration::from_secs(900);
    let status = loop {
        if let Some(s) = child.try_wait().map_err(|e| e.to_string())? {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            return Err("timed out".into());
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    if !status.success() {
        return Err(format!("exited with {status}"));
    }
    let colours = distinct_colours(&out)?;
    if colours < 1000 {
        return Err(format!("only {colours} distinct colours"));
    }
    Ok(format!("{} distinct colours in {}", colours, out.display()))
}

fn main() {
    let (mut passed, mut failed) = (0, 0);
    for name in ["reach_ball", "gltf_reach", "pick_up", "retarget"] {
        match shot(name) {
            Ok(msg) => {
                println!("test {name} ... ok ({msg})");
                passed += 1;
            }
            Err(e) => {
                println!("test {name} ... FAILED: {e}");
                failed += 1;
            }
        }
    }
    println!("{passed} passed, {failed} failed");
    if failed > 0 {
        std::process::exit(1);
    }
}
