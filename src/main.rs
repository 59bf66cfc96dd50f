fn main() -> std::process::ExitCode {
    // First, before the code compiled for this build's processor features runs.
    if !ddpm::platform::simd::check_processor(&mut std::io::stderr()) {
        return std::process::ExitCode::FAILURE;
    }
    ddpm::cli::main()
}
