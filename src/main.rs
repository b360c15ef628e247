//! The `grist` command. For now it prints its version; scenario runs come with the RON layer.

fn main() {
    println!("grist {}", env!("CARGO_PKG_VERSION"));
}
