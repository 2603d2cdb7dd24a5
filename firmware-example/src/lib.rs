//! Board support shared by the firmware's binaries: the MPS2 AN386 interrupt table
//! ([`an386`], what RTIC and cortex-m-rt need) and the CMSDK UART and timer drivers
//! ([`cmsdk`]).
#![no_std]

// The runtime (reset handler, exception table) whose `device` feature takes this table.
use cortex_m_rt as _;

pub mod an386;
pub mod cmsdk;
