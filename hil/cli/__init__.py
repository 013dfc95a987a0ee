"""The `shuttle-hil` command: `main` and the exit codes in `main`, the shared flags in `options`, and one
module per verb or family of verbs, each adding its own sub-parser (`register`) and running it."""
