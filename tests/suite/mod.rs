mod cli;
mod config;
mod log;
mod physics;
mod robot;
mod scene;
mod sensing;
mod util;
