/* host stand-in: everything is in host_fw.h */
#include "host_fw.h"
