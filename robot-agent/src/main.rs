use clap::Parser;

fn main() {
    let args = shared_types::process::ChildArgs::parse();
    if let Err(e) = robot_agent::adapter::run(&args) {
        eprintln!("robot-agent: {e}");
        std::process::exit(1);
    }
}
