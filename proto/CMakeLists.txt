# Filled by the service issues (proto v1, server, agent).
