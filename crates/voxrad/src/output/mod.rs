pub mod display;
pub mod export;
pub mod falsecolour;
pub mod io;
pub mod probe;
pub mod render;
pub mod smooth;
