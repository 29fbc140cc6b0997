// keeps the mmism_io target non-empty until the readers land
