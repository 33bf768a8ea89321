use clap::Parser;

fn main() {
    shared_types::process::catch_signals();
    let args = shared_types::process::ChildArgs::parse();
    if let Err(e) = robot_agent::adapter::run(&args) {
        eprintln!("robot-agent: {e}");
        std::process::exit(1);
    }
}
