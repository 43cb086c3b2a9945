//! Growing Neural Gas (to be written).
