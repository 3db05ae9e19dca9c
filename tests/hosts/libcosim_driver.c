/* A driver of libcosim (Open Simulation Platform) through its C API, libcosimc: a native
 * co-simulation engine no one here wrote.  Cross-compiled with mingw-w64 and linked against
 * the cosimc.dll of libcosimpy's win_amd64 wheel, it runs an SSP on Windows (under Wine):
 *
 *   libcosim_driver SSP STOP STEP
 *
 * libcosim reads the SSP (the parameter set each component's first binding names: the SSD's
 * defaults), unpacks and instantiates its FMUs, and steps them with its fixed-step (Jacobi)
 * algorithm; a buffered time-series observer records every Real output.  The driver prints a
 * header "k,<instance>.<output>,..." and one line per communication point, k then the values
 * (%.17g), as the C host (fmi_host.c) does; exit 0 done, 1 a failed call (libcosim's message
 * on stderr), 2 bad usage.
 *
 * The few declarations of libcosimc 0.11 it needs are its own (as fmi_types.h's are of FMI),
 * copied from libcosimc's include/cosim.h.
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <math.h>

typedef int64_t cosim_time_point; /* nanoseconds */
typedef int64_t cosim_duration;
typedef uint32_t cosim_value_reference;
typedef int cosim_slave_index;
typedef int64_t cosim_step_number;
typedef struct cosim_execution_s cosim_execution;
typedef struct cosim_observer_s cosim_observer;
typedef enum { COSIM_VARIABLE_TYPE_REAL } cosim_variable_type;
typedef enum {
    COSIM_VARIABLE_CAUSALITY_INPUT, COSIM_VARIABLE_CAUSALITY_PARAMETER,
    COSIM_VARIABLE_CAUSALITY_OUTPUT
} cosim_variable_causality;
typedef enum { COSIM_LOG_SEVERITY_WARNING = 3 } cosim_log_severity_level;
#define SLAVE_NAME_MAX_SIZE 1024
typedef struct {
    char name[SLAVE_NAME_MAX_SIZE];
    cosim_value_reference reference;
    int type, causality, variability;
} cosim_variable_description;
typedef struct {
    char name[SLAVE_NAME_MAX_SIZE];
    cosim_slave_index index;
} cosim_slave_info;

const char *cosim_last_error_message(void);
int cosim_log_setup_simple_console_logging(void);
void cosim_log_set_output_level(cosim_log_severity_level level);
cosim_execution *cosim_ssp_fixed_step_execution_create(const char *sspDir, bool startTimeDefined,
                                                       cosim_time_point startTime,
                                                       cosim_duration stepSize);
int cosim_execution_destroy(cosim_execution *execution);
size_t cosim_execution_get_num_slaves(cosim_execution *execution);
int cosim_execution_get_slave_infos(cosim_execution *execution, cosim_slave_info infos[],
                                    size_t numSlaves);
int cosim_slave_get_num_variables(cosim_execution *execution, cosim_slave_index slave);
int cosim_slave_get_variables(cosim_execution *execution, cosim_slave_index slave,
                              cosim_variable_description variables[], size_t numVariables);
cosim_observer *cosim_buffered_time_series_observer_create(size_t bufferSize);
int cosim_observer_start_observing(cosim_observer *observer, cosim_slave_index slave,
                                   cosim_variable_type type, cosim_value_reference reference);
int cosim_execution_add_observer(cosim_execution *execution, cosim_observer *observer);
int cosim_execution_simulate_until(cosim_execution *execution, cosim_time_point targetTime);
int64_t cosim_observer_slave_get_real_samples(cosim_observer *observer, cosim_slave_index slave,
                                              cosim_value_reference valueReference,
                                              cosim_step_number fromStep, size_t nSamples,
                                              double values[], cosim_step_number steps[],
                                              cosim_time_point times[]);
int cosim_observer_destroy(cosim_observer *observer);

typedef struct {
    cosim_slave_index slave;
    cosim_value_reference reference;
    double *values;
} Column;

static int failed(const char *what)
{
    fprintf(stderr, "%s: %s\n", what, cosim_last_error_message());
    return 1;
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: %s SSP STOP STEP\n", argv[0]);
        return 2;
    }
    double stop = atof(argv[2]), step = atof(argv[3]);
    size_t steps = (size_t)llround(stop / step);
    cosim_log_setup_simple_console_logging();
    cosim_log_set_output_level(COSIM_LOG_SEVERITY_WARNING);
    cosim_execution *execution = cosim_ssp_fixed_step_execution_create(
        argv[1], true, 0, (cosim_duration)llround(step * 1e9));
    if (execution == NULL) return failed("cosim_ssp_fixed_step_execution_create");
    size_t slaves = cosim_execution_get_num_slaves(execution);
    cosim_slave_info *infos = calloc(slaves, sizeof *infos);
    if (cosim_execution_get_slave_infos(execution, infos, slaves) != 0)
        return failed("cosim_execution_get_slave_infos");
    cosim_observer *observer = cosim_buffered_time_series_observer_create(steps + 16);
    if (observer == NULL || cosim_execution_add_observer(execution, observer) != 0)
        return failed("the observer");
    Column *columns = NULL;
    size_t count = 0;
    printf("k");
    for (size_t s = 0; s < slaves; s++) {
        int n = cosim_slave_get_num_variables(execution, infos[s].index);
        cosim_variable_description *variables = calloc((size_t)(n > 0 ? n : 1), sizeof *variables);
        if (n < 0 || cosim_slave_get_variables(execution, infos[s].index, variables, (size_t)n) < 0)
            return failed("cosim_slave_get_variables");
        for (int i = 0; i < n; i++) {
            if (variables[i].type != COSIM_VARIABLE_TYPE_REAL
                    || variables[i].causality != COSIM_VARIABLE_CAUSALITY_OUTPUT) continue;
            columns = realloc(columns, (count + 1) * sizeof *columns);
            columns[count] = (Column){infos[s].index, variables[i].reference,
                                      calloc(steps + 16, sizeof(double))};
            if (cosim_observer_start_observing(observer, infos[s].index, COSIM_VARIABLE_TYPE_REAL,
                                               variables[i].reference) != 0)
                return failed("cosim_observer_start_observing");
            printf(",%s.%s", infos[s].name, variables[i].name);
            count++;
        }
        free(variables);
    }
    printf("\n");
    if (cosim_execution_simulate_until(execution, (cosim_time_point)llround(stop * 1e9)) < 0)
        return failed("cosim_execution_simulate_until");
    cosim_step_number *numbers = calloc(steps + 16, sizeof *numbers);
    cosim_time_point *times = calloc(steps + 16, sizeof *times);
    size_t rows = steps + 1;
    for (size_t c = 0; c < count; c++) {
        int64_t got = cosim_observer_slave_get_real_samples(
            observer, columns[c].slave, columns[c].reference, 0, steps + 1, columns[c].values,
            numbers, times);
        if (got < 0) return failed("cosim_observer_slave_get_real_samples");
        if ((size_t)got < rows) rows = (size_t)got;
    }
    for (size_t r = 0; r < rows; r++) {
        printf("%zu", r);
        for (size_t c = 0; c < count; c++) printf(",%.17g", columns[c].values[r]);
        printf("\n");
    }
    cosim_execution_destroy(execution);
    cosim_observer_destroy(observer);
    return 0;
}
