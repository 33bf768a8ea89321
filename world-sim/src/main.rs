use clap::Parser;

fn main() {
    shared_types::process::catch_signals();
    let args = shared_types::process::ChildArgs::parse();
    if let Err(e) = world_sim::adapter::run(&args) {
        eprintln!("world-sim: {e}");
        std::process::exit(1);
    }
}
