//! Linking of the extension module: when maturin builds the wheel it sets
//! `PYO3_BUILD_EXTENSION_MODULE` and the module does not link libpython (the interpreter that
//! imports it provides the symbols; on macOS the linker is told so). Every other build (the
//! workspace's `cargo test` and clippy) links libpython, and the rpath set here lets the
//! crate's test binary find it where the interpreter keeps it (pyenv's lib/, for example)
//! without LD_LIBRARY_PATH. pyo3-build-config emits the rpath only when libpython is linked.

fn main() {
    pyo3_build_config::add_extension_module_link_args();
    pyo3_build_config::add_libpython_rpath_link_args();
}
