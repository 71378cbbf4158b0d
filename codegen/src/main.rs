fn main() -> std::process::ExitCode {
    polesynth::cli::main()
}
