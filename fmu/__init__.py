"""The plant FMU's C sources and modelDescription.xml, package data of hil.plant.fmu: an installed
bench builds the FMU from them."""
