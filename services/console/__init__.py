"""The operator console: a web page that sets goals and shows the network, camera and arena live."""
