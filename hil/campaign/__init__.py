"""Monte Carlo campaigns: dispersed scenarios through the whole bench, case by case, on this machine or
on a Dask cluster."""
