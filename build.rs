//! Lets the `actaim` binary and this package's tests find libtorch (when
//! built with it: the `torch` feature).
fn main() {
    #[cfg(feature = "torch")]
    actaim_torch_rpath::emit(std::path::Path::new(env!("CARGO_MANIFEST_DIR")));
}
