# Integration and end-to-end tests (real files, real processes, real sockets).
