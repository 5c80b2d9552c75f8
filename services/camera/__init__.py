"""A camera source for the real robot: any OpenCV VideoCapture (device, file, URL) on the bus."""
