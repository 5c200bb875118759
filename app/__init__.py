"""RLPR Lab: the command line, the web app and its REST API (a thin layer over sim/ and rlpr/)."""
