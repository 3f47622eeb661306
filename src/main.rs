fn main() {
    std::process::exit(sloshing_opt::cli::main());
}
