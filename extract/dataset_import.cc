// Importers of the published datasets: written next.
