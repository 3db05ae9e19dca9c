"""Reading the system structure (SSD) and parameter sets (SSV); packing the SSP."""
