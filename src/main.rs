use std::process::ExitCode;

fn main() -> ExitCode {
    match lure::cli::run() {
        Ok(code) => code,
        Err(err) => {
            // A closed pipe (`lure ... | head`) is not an error.
            if err
                .chain()
                .any(|e| e.downcast_ref::<std::io::Error>().is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe))
            {
                return ExitCode::SUCCESS;
            }
            eprintln!("error: {err:#}");
            ExitCode::from(2)
        }
    }
}
