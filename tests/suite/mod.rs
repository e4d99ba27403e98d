mod cli;
mod config;
mod physics;
mod robot;
mod sensing;
mod util;
