# The raw Robobarista dataset: an archive downloaded from data.url (sha256 checked)
# or a copy on disk at data.path (a folder in the raw layout, or an archive).
source: robobarista
url: null
sha256: null
path: null
