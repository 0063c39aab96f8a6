"""FlightLog -> numbers and images. numpy/OpenCV only; no web or database imports."""
