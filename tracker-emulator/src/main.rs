use clap::Parser;

fn main() {
    shared_types::process::catch_signals();
    let args = shared_types::process::ChildArgs::parse();
    if let Err(e) = tracker_emulator::adapter::run(&args) {
        eprintln!("tracker-emulator: {e}");
        std::process::exit(1);
    }
}
