"""The scenario library: HIL test cases (TOML), package data of hil.scenarios, so that `hil run NAME`
finds them in an installed bench."""
