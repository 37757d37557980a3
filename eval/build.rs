//! Lets this package's tests find libtorch.
fn main() {
    actaim_torch_rpath::emit(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".."));
}
