"""The interface control document: the DBC, the E2E codec and the CAN buses built from python-can configuration."""
