//! Compiles `proto/plahx.proto` with the vendored protoc, so no system protoc is needed.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let protoc = protoc_bin_vendored::protoc_bin_path()?;
    // prost-build reads PROTOC; the build script is single-threaded.
    std::env::set_var("PROTOC", protoc);
    println!("cargo:rerun-if-changed=proto/plahx.proto");
    tonic_prost_build::configure().compile_protos(&["proto/plahx.proto"], &["proto"])?;
    Ok(())
}
