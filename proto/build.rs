//! Compiles the `.proto` files with the vendored protoc, so no system protoc is needed:
//! `proto/plahx.proto` (the cluster's schema) and `proto/bench.proto` (the echo service of
//! `plahx bench cluster`).

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let protoc = protoc_bin_vendored::protoc_bin_path()?;
    // prost-build reads PROTOC; the build script is single-threaded.
    std::env::set_var("PROTOC", protoc);
    println!("cargo:rerun-if-changed=proto/plahx.proto");
    println!("cargo:rerun-if-changed=proto/bench.proto");
    tonic_prost_build::configure()
        .compile_protos(&["proto/plahx.proto", "proto/bench.proto"], &["proto"])?;
    Ok(())
}
