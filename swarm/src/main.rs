fn main() {
    std::process::exit(swarm::app::main());
}
